"""The online inference's proposal sets and rollout plans, and the Quickstart's gait walking."""

from __future__ import annotations

import csv
import json
import statistics

import pytest
import torch
import yaml
from conftest import REPO, run, synthetic_library

from dcgait.baselines import nearest_examples
from dcgait.evaluators import make_evaluator
from dcgait.factor_graph import FactorGraph
from dcgait.features import FeatureSpec
from dcgait.gait_modes import ModesConfig, fit_modes
from dcgait.inference import ProposalPlan, judge, propose
from dcgait.robot import PRESETS, Morphology
from dcgait.seeds import SeedPlan
from dcgait.sim import SimConfig, Terrain
from dcgait.verify import median_reward

SMALL = FeatureSpec.from_dict(
    yaml.safe_load((REPO / "dcgait/conf/features/small.yaml").read_text()))


def plan(**overrides) -> ProposalPlan:
    return ProposalPlan.from_mapping({**yaml.safe_load(
        (REPO / "dcgait/conf/search/default.yaml").read_text()), **overrides})


def test_the_shipped_plans_spend_the_papers_64_rollouts():
    for name, words in (
            ("default", "16 proposals (8 model beams, 8 library gaits) x 2 rollouts, the nearest "
                        "library gait and the best other x 16 more, chosen on those: 64 "
                        "rollouts"),
            ("adapt", "16 proposals (8 model beams, 8 model draws) x 2 rollouts, the 4 best x 8 "
                      "more: 64 rollouts"),
            ("paper", "8 model beams x 8 rollouts: 64 rollouts")):
        shipped = ProposalPlan.from_mapping(
            yaml.safe_load((REPO / f"dcgait/conf/search/{name}.yaml").read_text()))
        assert shipped.describe() == words and shipped.total_rollouts == 64


@pytest.mark.parametrize("overrides,message", [
    ({"retrieved": -1}, "search.retrieved=-1: need an integer >= 0"),
    ({"width": 0}, "search.width=0: need an integer >= 1"),
    ({"rollouts": 2.5}, "search.rollouts=2.5: need an integer >= 1"),
    ({"proposals": 12}, "search.proposals=12 is less than search.width=8 + "
                         "search.retrieved=8"),
    ({"keep": 17}, "search.keep=17 is more than search.proposals=16"),
    ({"beams": 8}, "search: expected keys width, retrieved, proposals"),
    ({"incumbent": "yes"}, "search.incumbent='yes': need true or false"),
    ({"challenge": "mean"}, "search.challenge='mean': need one of median, paired"),
    ({"keep": 1}, "search.keep=1: with search.incumbent=true keep >= 2"),
    ({"retrieved": 0, "proposals": 8}, "search.incumbent=true needs search.retrieved >= 1"),
])
def test_a_bad_plan_is_one_line_naming_the_key(overrides, message):
    with pytest.raises(ValueError, match=message.replace("+", r"\+")):
        plan(**overrides)


def test_proposals_are_beams_then_the_nearest_library_gaits_then_draws():
    model = FactorGraph(SMALL)
    library = synthetic_library(6, seed=1, robots=(PRESETS["normal"], PRESETS["tall"]))
    robot = Morphology.preset("tall")
    proposals = propose(model, library, robot, 0.02, "walk",
                        plan(width=2, retrieved=3, proposals=7))
    assert [p.source for p in proposals] == ["beam"] * 2 + ["library"] * 3 + ["draw"] * 2
    assert [p.label for p in proposals[:2] + proposals[5:]] == [
        "model beam 0", "model beam 1", "model draw 0", "model draw 1"]
    near = nearest_examples(library, SMALL, robot, 0.02, 3)
    assert [p.provenance["id"] for p in proposals[2:5]] == [ex.id for ex in near]
    assert all(p.label == f"library gait {p.provenance['id']}" and p.log_likelihood is None
               and p.params.equal(ex.params_tensor()) for p, ex in zip(proposals[2:5], near))
    # a library smaller than `retrieved` gives what it has
    assert len(propose(model, library.examples[:1], robot, 0.02, "walk",
                       plan(width=2, retrieved=3, proposals=5))) == 3


def test_gait_mode_beams_are_library_gaits_other_than_the_nearest():
    library = synthetic_library(8, seed=1, robots=(PRESETS["normal"], PRESETS["tall"]))
    model = fit_modes(library, SMALL, ModesConfig(epochs=100))
    robot = Morphology.preset("tall")
    proposals = propose(model, library, robot, 0.02, "walk",
                        plan(width=2, retrieved=3, proposals=7))
    assert [p.source for p in proposals] == ["beam"] * 2 + ["library"] * 3 + ["draw"] * 2
    near = [p.params for p in proposals[2:5]]
    for p in proposals[:2]:
        assert not any(p.params.equal(gait) for gait in near)
        mode = library[p.provenance["mode"]].params_tensor()
        assert p.params.equal(mode) == p.provenance["exact"]
        what = "library gait" if p.provenance["exact"] else "a variant of"
        assert p.label == f"model beam {p.provenance['beam']} ({what} {p.provenance['mode']})"


@pytest.mark.parametrize("incumbent", [False, True])
def test_judge_screens_on_the_seed_plans_seeds(incumbent):
    two_rounds = plan(width=1, retrieved=3, proposals=4, keep=2, rollouts=3,
                      screen_rollouts=1, incumbent=incumbent)
    proposals = propose(FactorGraph(SMALL),
                        synthetic_library(3, seed=2, robots=(PRESETS["normal"],)),
                        PRESETS["normal"], 0.0, "walk", two_rounds)
    with make_evaluator("serial", SimConfig(duration=0.5, startup=0.1, settle=0.05)) as ev:
        results, chosen = judge(proposals, PRESETS["normal"], Terrain(), ev, two_rounds)
    seeds = SeedPlan(1000000)
    finalists = [i for i, rs in enumerate(results) if len(rs) == 4]
    assert len(finalists) == 2 and chosen in finalists
    assert all(rs[0].seed == seeds.screen(1)[0] for rs in results)
    assert all([r.seed for r in results[i][1:]] == seeds.protocol(3) for i in finalists)
    # with an incumbent: the nearest library gait goes on, and the second round alone decides
    judged = 1 if incumbent else 0
    assert not incumbent or 1 in finalists
    assert median_reward(results[chosen][judged:]) == max(median_reward(results[i][judged:])
                                                          for i in finalists)


def test_the_quickstart_gait_walks_forward_on_fresh_rollouts(tmp_path):
    """``dcgait infer`` (shipped model and library, normal robot, flat ground) on a smaller
    screening budget chooses a gait whose fresh median walks at least 0.4 m forward."""
    out = run("infer.py", "evaluator=serial", "search.screen_rollouts=1", "search.keep=2",
              "search.rollouts=2", f"hydra.run.dir={tmp_path}")
    assert out.returncode == 0, out.stderr[-2000:]
    doc = json.loads((tmp_path / "beams.json").read_text())
    chosen = doc["beams"][doc["chosen"]]
    used = {s for b in doc["beams"] for s in b["seeds"]}
    fresh = SeedPlan(doc["provenance"]["seed"]).fresh(4)
    assert not used & set(fresh)
    params = torch.tensor(chosen["params"], dtype=torch.float64).expand(len(fresh), -1)
    with make_evaluator("serial", SimConfig()) as ev:
        results = ev.evaluate(Morphology(**doc["robot"]), Terrain(**doc["terrain"]), params,
                              fresh)
    forward = statistics.median(r.y_dist for r in results)
    assert forward >= 0.4, (chosen["label"], [r.y_dist for r in results])



def test_the_infer_study_writes_its_cells_and_the_across_cells_effect(tmp_path):
    out = run("infer_study.py", "evaluator=serial", "sim.duration=0.5", "sim.startup=0.1",
              "sim.settle=0.05", "presets=[normal,tall]", "obstacle_heights=[0.0]",
              "fresh_rollouts=2", "runs=2", "search.screen_rollouts=1", "search.keep=2",
              "search.rollouts=1", "bootstrap_resamples=100", f"out={tmp_path / 'infer'}",
              f"hydra.run.dir={tmp_path / 'run'}")
    assert out.returncode == 0, out.stderr[-2000:]
    with (tmp_path / "infer" / "cells.csv").open() as f:
        cells = list(csv.DictReader(f))
    assert [(c["robot"], c["height"]) for c in cells] == [("normal", "0.0"), ("tall", "0.0"),
                                                         ("across cells", "")]
    with (tmp_path / "infer" / "runs.csv").open() as f:
        runs = list(csv.DictReader(f))
    assert [(r["robot"], r["run"], r["seed"]) for r in runs] == [
        (robot, str(k), str(1000000 + 1000 * k)) for robot in ("normal", "tall") for k in (0, 1)]
    with (tmp_path / "infer" / "rollouts.csv").open() as f:
        rollouts = list(csv.DictReader(f))
    fresh = {k: SeedPlan(1000000 + 1000 * k).fresh(2) for k in (0, 1)}
    assert not set(fresh[0]) & set(fresh[1])
    assert sorted(int(r["seed"]) for r in rollouts) == sorted((fresh[0] + fresh[1]) * 4)
    for cell in cells[:2]:
        def rewards(method, robot=cell["robot"]):
            return {(r["run"], int(r["seed"])): float(r["reward"]) for r in rollouts
                    if r["robot"] == robot and r["method"] == method}
        ours, theirs = rewards("infer"), rewards("nearest_library")
        assert len(ours) == 4 and ours.keys() == theirs.keys()
        assert float(cell["effect"]) == pytest.approx(
            statistics.mean(ours[k] - theirs[k] for k in ours))
        assert int(cell["seeds"]) == 4
    assert float(cells[2]["effect"]) == pytest.approx(
        statistics.mean(float(c["effect"]) for c in cells[:2]))
    record = json.loads((tmp_path / "infer" / "provenance.json").read_text())
    assert record["git_revision"] and record["seed"] == 1000000 and record["library_sha256"]
    text = (tmp_path / "infer" / "report.md").read_text()
    assert "**Across the 2 cells**" in text and "of 2 job runs per cell" in text
    assert "of the 4 job runs" in text
    (tmp_path / "infer" / "report.md").unlink()
    again = run("infer_study.py", "report_only=true", f"out={tmp_path / 'infer'}",
                f"hydra.run.dir={tmp_path / 'run2'}")
    assert again.returncode == 0, again.stderr[-2000:]
    assert (tmp_path / "infer" / "report.md").read_text() == text


def test_the_infer_study_refuses_a_bad_run_count(tmp_path):
    out = run("infer_study.py", "runs=0", f"out={tmp_path / 'infer'}",
              f"hydra.run.dir={tmp_path / 'run'}")
    assert out.returncode != 0 and "runs=0" in out.stderr and "Traceback" not in out.stderr
