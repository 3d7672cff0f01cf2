"""The adaptation study end to end on real PyBullet rollouts (tiny), its resume and its
config's one-line errors."""

from __future__ import annotations

import csv
import json
import subprocess
import sys

import pytest
import torch

from dcgait.evaluators import make_evaluator
from dcgait.sim import SimConfig
from dcgait.studies.adapt import AdaptStudy, AdaptStudyConfig

TINY = {"conditions": ["LM_missing"], "validation": [], "arms": ["ite", "random"],
        "runs": 1, "trials": 2, "checkpoints": [1, 2], "fresh_rollouts": 2,
        "reference_rollouts": 1}


class Counting:
    """A serial evaluator that counts its rollouts."""

    def __init__(self) -> None:
        self.inner = make_evaluator("serial", SimConfig(duration=0.5, startup=0.1, settle=0.05))
        self.rollouts = 0

    def evaluate(self, robot, terrain, params, seeds):
        self.rollouts += len(seeds)
        return self.inner.evaluate(robot, terrain, params, seeds)

    def evaluate_descriptors(self, robot, terrain, params, seeds):
        self.rollouts += len(seeds)
        return self.inner.evaluate_descriptors(robot, terrain, params, seeds)


@pytest.fixture(scope="module")
def inputs(library_and_map):
    return library_and_map


def study(tmp_path, inputs, ev, **changes):
    library, maps = inputs
    return AdaptStudy(AdaptStudyConfig.from_dict({**TINY, **changes}), ev, library, maps,
                      None, tmp_path, {"test": True}, log=lambda line: None)


def test_a_tiny_study_runs_writes_its_report_and_resumes(tmp_path, inputs):
    ev = Counting()
    first = study(tmp_path, inputs, ev)
    first.run()
    first.write()
    assert ev.rollouts > 0
    records = json.loads((tmp_path / "checkpoint.json").read_text())["records"]
    assert set(records) == {"normal_LM_missing|ite|0", "normal_LM_missing|random|0"}
    rows = list(csv.DictReader((tmp_path / "rollouts.csv").open()))
    # 2 arms x 2 checkpoints x 2 fresh rollouts, and the intact reference's 2
    assert len(rows) == 2 * 2 * 2 + 2
    assert {r["method"] for r in rows} == {"ite", "random", "intact_reference"}
    fresh = {r["seed"] for r in rows}
    assert len(fresh) == 2  # every gait judged on the same fresh seeds
    report = (tmp_path / "report.md").read_text()
    assert "| cell | split | kind | ite | random |" in report
    assert "| normal_LM_missing | test | single leg |" in report
    assert (tmp_path / "adapt.png").is_file()
    invocations = json.loads((tmp_path / "provenance.json").read_text())["invocations"]
    maps = {p: {"elites": len(m), "best": float(m.rewards.max())} for p, m in inputs[1].items()}
    assert invocations == [{"test": True, "records_before": 0, "maps": maps}]
    # the report names the maps the trials ran with, as recorded
    assert f"normal: {maps['normal']['elites']} elites" in report

    # resumed: nothing is redone
    again = Counting()
    study(tmp_path, inputs, again).run()
    assert again.rollouts == 0

    # a lost record is redone, alone, and the same (its seeds are its own); the judgement of
    # a gait already judged in the cell is not
    state = json.loads((tmp_path / "checkpoint.json").read_text())
    lost = state["records"].pop("normal_LM_missing|random|0")
    (tmp_path / "checkpoint.json").write_text(json.dumps(state))
    redo = Counting()
    study(tmp_path, inputs, redo).run()
    redone = json.loads((tmp_path / "checkpoint.json").read_text())["records"][
        "normal_LM_missing|random|0"]
    assert redo.rollouts == 2  # its two trials
    assert [t["reward"] for t in redone["trials"]] == [t["reward"] for t in lost["trials"]]
    assert redone["recommended"] == lost["recommended"]


def test_the_report_sets_the_damage_ceiling_beside_the_arms(tmp_path, inputs):
    s = study(tmp_path, inputs, Counting(), arms=["pre_damage"])
    s.run()
    s.write()
    assert "ceiling" not in (tmp_path / "report.md").read_text()
    ref = s.state["references"]["normal"]["fresh_median"]
    s.ceilings = {"normal_LM_missing": 0.5 * ref}
    s.write()
    report = (tmp_path / "report.md").read_text()
    assert "| cell | split | kind | pre_damage | ceiling |" in report
    assert "| normal_LM_missing | test | single leg |" in report
    assert report.count(" | 0.50 |") >= 2  # the cell and its kind's median
    s.ga_ceilings = {"normal_LM_missing": 0.25 * ref}
    s.write()
    report = (tmp_path / "report.md").read_text()
    assert "| cell | split | kind | pre_damage | ceiling | GA |" in report
    assert report.count(" | 0.50 | 0.25 |") >= 2


def test_a_checkpoint_of_another_configuration_is_refused(tmp_path, inputs):
    ev = Counting()
    study(tmp_path, inputs, ev, arms=["pre_damage"]).run()
    with pytest.raises(ValueError, match="another configuration .*fresh_rollouts"):
        study(tmp_path, inputs, ev, arms=["pre_damage"], fresh_rollouts=3)


@pytest.mark.parametrize("change, key", [
    ({"runs": 0}, "adapt_study.runs=0"),
    ({"arms": ["ite", "bandit"]}, "adapt_study.arms="),
    ({"checkpoints": [1, 32]}, "adapt_study.checkpoints="),
    ({"designs": {"x": {"prior": "oracle", "rollouts": 1}}}, "adapt_study.designs="),
    ({"designs": {"x": {"prior": "learned_library", "rollouts": 1, "unload": 1.0}}},
     "adapt_study.designs="),
    ({"trails": 16}, "adapt_study.trails: unknown key"),
])
def test_a_bad_config_is_one_line_naming_its_key(change, key):
    with pytest.raises(ValueError) as e:
        AdaptStudyConfig.from_dict({**TINY, **change})
    assert str(e.value).startswith(key) and "\n" not in str(e.value)


def test_the_job_refuses_a_bad_config_in_one_line(tmp_path):
    done = subprocess.run([sys.executable, "-m", "dcgait.jobs.adapt_study", "study.runs=0",
                           f"out={tmp_path}"], capture_output=True, text=True, timeout=300,
                          cwd=tmp_path)
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [
        "error: adapt_study.runs=0: need an integer >= 1"]


def test_a_design_may_start_from_the_pre_damage_gait_and_unload_the_lost_leg(tmp_path,
                                                                             inputs):
    designs = {"pre": {"prior": "ite", "rollouts": 1, "unload": 1.0, "first": "pre_damage"}}
    s = study(tmp_path, inputs, Counting(), arms=["dcgait"], designs=designs)
    s.run()
    ref = s.state["references"]["normal"]["gait"]
    record = s.state["records"]["normal_LM_missing|design:pre|0"]
    # the first trial is the gait the robot walked with (the prior's own map gait when the
    # map holds it, else a gait the prior places)
    pre = torch.tensor(s.state["gaits"][ref], dtype=torch.float64)
    held = [i for i, p in enumerate(inputs[1]["normal"].params) if torch.equal(p, pre)]
    assert record["trials"][0]["label"] == (f"map {held[0]}" if held else "user gait 1")
    assert len(record["trials"]) == 2 and record["trials"][1]["label"] != \
        record["trials"][0]["label"]
    assert s.arm_spec("dcgait")["unload"] == 1.0
    assert s.arm_spec("ite")["unload"] == 0.0 and s.arm_spec("ite")["first"] == "prior"
    assert ref in s.state["gaits"]
    with pytest.raises(ValueError, match="adapt_study.designs="):
        AdaptStudyConfig.from_dict({**TINY, "designs": {"x": {"prior": "ite", "rollouts": 1,
                                                              "first": "oracle"}}})


def test_hold_is_in_the_specs_of_the_designs_that_set_it_only(tmp_path, inputs):
    designs = {"plain": {"prior": "ite", "rollouts": 1},
               "held": {"prior": "ite", "rollouts": 1, "hold": 1.0}}
    s = study(tmp_path, inputs, Counting(), arms=["dcgait"], designs=designs)
    assert "hold" not in s.arm_spec("design:plain")  # its committed records stay valid
    assert s.arm_spec("design:held")["hold"] == 1.0
    with pytest.raises(ValueError, match="hold \\(>= 0\\)"):
        AdaptStudyConfig.from_dict({**TINY, "designs": {"x": {"prior": "ite", "rollouts": 1,
                                                              "hold": -1.0}}})


def test_a_study_grows_by_runs_without_redoing_any(tmp_path, inputs):
    ev = Counting()
    study(tmp_path, inputs, ev, arms=["random"]).run()
    more = Counting()
    grown = study(tmp_path, inputs, more, arms=["random"], runs=2)
    grown.run()
    assert set(grown.state["records"]) == {"normal_LM_missing|random|0",
                                           "normal_LM_missing|random|1"}
    assert 2 <= more.rollouts <= 2 + 2 * 2  # its trials and at most two new judgements


def test_designs_grow_the_choice_is_made_again_and_the_damage_prior_needs_its_data(
        tmp_path, inputs):
    from dcgait.adapt import DamageRollouts

    library, maps = inputs
    gait_map = maps["normal"]
    legs = ("LF", "LM", "LB", "RF", "RM", "RB")
    damage = DamageRollouts(
        "normal", tuple(f"{leg}_missing" for leg in legs), torch.eye(6, dtype=torch.bool),
        torch.arange(len(gait_map)), gait_map.params,
        torch.stack([gait_map.rewards - gait_map.descriptors[:, k] for k in range(6)]),
        gait_map.descriptors.expand(6, -1, -1).clone())
    first = {"ite": {"prior": "ite", "rollouts": 1}}
    validated = {**TINY, "validation": ["LM_missing"], "arms": ["dcgait"]}
    ev = Counting()
    AdaptStudy(AdaptStudyConfig.from_dict({**validated, "designs": first}), ev, library, maps,
               None, tmp_path, log=lambda line: None).run()
    grown = {**first, "damage": {"prior": "damage", "rollouts": 1}}
    config = AdaptStudyConfig.from_dict({**validated, "designs": grown})
    with pytest.raises(ValueError, match="damage_rollouts.normal: .*dcgait damage-rollouts"):
        AdaptStudy(config, ev, library, maps, None, tmp_path)
    more = Counting()
    s = AdaptStudy(config, more, library, maps, None, tmp_path, log=lambda line: None,
                   damage_rollouts={"normal": damage})
    s.run()
    assert list(s.state["choice"]["scores"]) == ["ite", "damage"]
    assert "normal_LM_missing|design:ite|0" in s.state["records"]
    assert 2 <= more.rollouts <= 2 + 2 * 2  # only the new design's trials and judgements
    record = s.state["records"]["normal_LM_missing|design:damage|0"]
    assert {t["source"] for t in record["trials"]} <= {"damage", "refine"}
    assert record["spec"]["prior"] == "damage"
    # the prior of a cell learns from the other damages: not LM's, nor its mirror RM's
    assert set(s._damage_prior(s.cells[0]).exclude) == {"LM_missing", "RM_missing"}


def test_reproduce_runs_the_adaptation_study_as_its_adapt_stage(tmp_path):
    from conftest import run

    tiny = ["study.robots=[normal]", "study.conditions=[LM_missing]", "study.validation=[]",
            "study.arms=[ite,pre_damage]", "study.runs=1", "study.trials=1",
            "study.checkpoints=[1]", "study.fresh_rollouts=2", "study.reference_rollouts=1",
            "sim.duration=0.5", "sim.startup=0.1", "sim.settle=0.05"]
    done = run("reproduce.py", "stages=[adapt]",
               "adapt_study=[" + ",".join(f"'{o}'" for o in tiny) + "]",
               f"hydra.run.dir={tmp_path}")
    assert done.returncode == 0, done.stderr[-2000:]
    state = json.loads((tmp_path / "adapt" / "checkpoint.json").read_text())
    assert sorted(state["records"]) == ["normal_LM_missing|ite|0",
                                        "normal_LM_missing|pre_damage|0"]
    report = (tmp_path / "report.md").read_text()
    summary = (tmp_path / "adapt" / "readme.md").read_text().strip()
    assert "## Adaptation to damage" in report and summary in report


def test_design_seeds_sit_after_the_study_arms_whatever_arms_are_known(tmp_path, inputs):
    s = study(tmp_path, inputs, Counting(), designs={"a": {"prior": "ite", "rollouts": 1},
                                                     "b": {"prior": "ite", "rollouts": 2}})
    cell, base = s.cells[0], 91_000_000
    # the layout the committed damage study ran with: arms 0..5, designs 6, 7, ...
    assert s.trial_seeds(cell, "ite", 1, 2) == [base + 10_000 + 1_000, base + 11_001]
    assert s.trial_seeds(cell, "design:a", 0, 1) == [base + 60_000]
    assert s.trial_seeds(cell, "design:b", 0, 1) == [base + 70_000]
    trials = [a for a in ("dcgait", "ite", "retrieval", "random", "cma")]
    blocks = {s.trial_seeds(cell, a, 0, 1)[0] for a in trials}
    assert len(blocks) == len(trials)
    assert not blocks & {s.trial_seeds(cell, f"design:{d}", 0, 1)[0] for d in "ab"}


def test_the_learned_library_prior_offers_the_map_and_the_nearest_library_gaits(tmp_path,
                                                                                inputs):
    import yaml

    from dcgait.cli import CONF
    from dcgait.features import FeatureSpec

    library, maps = inputs
    spec = FeatureSpec(yaml.safe_load((CONF / "features" / "expanded.yaml").read_text()))
    config = AdaptStudyConfig.from_dict({**TINY, "arms": ["dcgait"], "retrieved": 2, "designs": {
        "both": {"prior": "learned_library", "rollouts": 1}}})
    s = AdaptStudy(config, Counting(), library, maps, spec, tmp_path, log=lambda line: None)
    s.reference("normal")
    cell = s.cells[0]
    c = s._prior("learned_library", cell).candidates()
    gait_map = inputs[1]["normal"]
    assert len(c) == len(gait_map) + 2
    assert c.labels[-2].startswith("library ") and c.labels[0] == gait_map.labels[0]
    assert c.features.shape == (len(c), 48) and bool((c.sd > 0).all())
    s.run()
    record = s.state["records"]["normal_LM_missing|design:both|0"]
    assert len(record["trials"]) == 2 and set(record["recommended"]) == {"1", "2"}


def test_a_fixed_design_is_dcgaits_without_validation_cells_and_may_change(tmp_path, inputs):
    designs = {"ite": {"prior": "ite", "rollouts": 1},
               "ite_held": {"prior": "ite", "rollouts": 1, "hold": 1.0}}
    s = study(tmp_path, inputs, Counting(), arms=["dcgait", "random"], designs=designs)
    s.run()
    assert s.state["choice"]["design"] == "ite"
    kept = s.state["records"]["normal_LM_missing|random|0"]
    more = Counting()
    s = study(tmp_path, inputs, more, arms=["dcgait", "random"], designs=designs,
              fixed_design="ite_held")
    s.run()
    assert s.state["choice"]["design"] == "ite_held"
    assert "normal_LM_missing|design:ite_held|0" in s.state["records"]
    assert s.state["records"]["normal_LM_missing|random|0"] == kept  # not run again
    assert 0 < more.rollouts <= 2 + 2 * 2  # only the fixed design's trials and judgements
    s.write()
    report, readme = (tmp_path / "report.md").read_text(), (tmp_path / "readme.md").read_text()
    assert "Fixed, not chosen on this study's cells (it has no validation cells): " \
           "`ite_held`" in report and "Chosen on the validation cells" not in report
    assert f"(`results/{tmp_path.name}/`" in readme
    assert "design `ite_held`, fixed, not chosen on this study's cells) after 2 trials" in readme
    with pytest.raises(ValueError, match="adapt_study.fixed_design='other': need null or one"):
        AdaptStudyConfig.from_dict({**TINY, "designs": designs, "fixed_design": "other"})
    with pytest.raises(ValueError, match="fixed_design='ite_held': the study has validation"):
        study(tmp_path / "v", inputs, Counting(), arms=["dcgait"], designs=designs,
              validation=["LM_missing"], fixed_design="ite_held").run()


def test_the_paper_arm_tries_the_factor_graphs_beams_in_turn_and_may_be_appended(tmp_path,
                                                                                 inputs):
    from dcgait.factor_graph import load_checkpoint
    from dcgait.registry import DEFAULT_MODEL

    model, _ = load_checkpoint(DEFAULT_MODEL)
    first = study(tmp_path, inputs, Counting(), arms=["ite"])
    first.run()
    kept = first.state["records"]["normal_LM_missing|ite|0"]
    with pytest.raises(ValueError, match="the paper arm needs a factor graph"):
        study(tmp_path, inputs, Counting(), arms=["ite", "paper"])
    library, maps = inputs
    more = Counting()
    s = AdaptStudy(AdaptStudyConfig.from_dict({**TINY, "arms": ["ite", "paper"]}), more,
                   library, maps, None, tmp_path, log=lambda line: None, paper_model=model)
    s.run()
    assert s.state["records"]["normal_LM_missing|ite|0"] == kept  # not run again
    record = s.state["records"]["normal_LM_missing|paper|0"]
    assert [t["label"] for t in record["trials"]] == ["beam 1", "beam 2"]  # 2 trials, 8 beams
    beams = model.beams(s.cells[0].robot, 0.0, width=8)[1].to(torch.float64)
    better = 1 + int(record["trials"][1]["reward"] > record["trials"][0]["reward"])
    assert record["recommended"]["1"]["label"] == "paper beam 1"
    assert record["recommended"]["2"]["label"] == f"paper beam {better}"
    gait = s.state["gaits"][record["recommended"]["2"]["gait"]]
    assert torch.equal(torch.tensor(gait, dtype=torch.float64), beams[better - 1])
    judged = len({v["gait"] for v in record["recommended"].values()})
    assert more.rollouts == 2 + 2 * judged  # its two trials; each gait judged on 2 fresh
