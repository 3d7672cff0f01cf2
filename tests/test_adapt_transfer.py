"""The adaptation study on unseen robots and new heights end to end on real PyBullet rollouts
(tiny): its cells, its GA reference, parts run apart and joined, its one-line errors."""

from __future__ import annotations

import csv
import json
import statistics
import subprocess
import sys

import pytest
import torch
import yaml

from dcgait.cli import CONF
from dcgait.evaluators import make_evaluator
from dcgait.features import FeatureSpec
from dcgait.sim import SimConfig
from dcgait.studies.adapt_transfer import TransferStudy, TransferStudyConfig

TINY_GA = {"population": 4, "generations": 1, "offspring": 2, "rollouts": 1, "reevaluate": 1,
           "reselect": 1, "reselect_rollouts": 1}
TINY = {"robots": ["normal"], "unseen_robots": 1, "heights": [0.0, 0.02],
        "new_heights": {"normal": [0.015]}, "arms": ["dcgait", "nearest"],
        "designs": {"learned": {"prior": "learned", "rollouts": 1}}, "runs": 1, "trials": 2,
        "checkpoints": [1, 2], "fresh_rollouts": 2, "ga": TINY_GA, "retrieved": 2}


@pytest.fixture(scope="module")
def inputs(library_and_map):
    spec = FeatureSpec(yaml.safe_load((CONF / "features" / "expanded.yaml").read_text()))
    return (*library_and_map, spec)


def evaluator():
    return make_evaluator("serial", SimConfig(duration=0.5, startup=0.1, settle=0.05))


def study(out, inputs, **changes):
    library, maps, spec = inputs
    return TransferStudy(TransferStudyConfig.from_dict({**TINY, **changes}), evaluator(),
                         library, maps, spec, out, {"test": True}, log=lambda line: None)


def test_cells_are_robots_no_library_holds_and_presets_at_new_heights(tmp_path, inputs):
    s = study(tmp_path, inputs)
    assert [(c.name, c.kind, c.height) for c in s.cells] == [
        ("u00_h0.000", "unseen robot", 0.0), ("u00_h0.020", "unseen robot", 0.02),
        ("normal_h0.015", "new height", 0.015)]
    held = {tuple(ex.morphology.lengths().flatten().tolist()) for ex in inputs[0]}
    assert tuple(s.cells[0].robot.lengths().flatten().tolist()) not in held
    assert s.terrain(s.cells[1]).obstacle_height == 0.02
    # the same seed draws the same robots; another seed others
    again = study(tmp_path / "again", inputs).cells[0].robot
    other = study(tmp_path / "other", inputs, unseen_seed=8).cells[0].robot
    assert torch.equal(again.lengths(), s.cells[0].robot.lengths())
    assert not torch.equal(other.lengths(), s.cells[0].robot.lengths())
    # a preset at a height its library holds is not unseen
    with pytest.raises(ValueError, match="normal_h0.010 is in a library"):
        study(tmp_path / "held", inputs, new_heights={"normal": [0.01]})


def test_its_design_seeds_sit_after_its_seven_arms(tmp_path, inputs):
    s = study(tmp_path, inputs)
    # the layout the committed unseen-robot study ran with
    assert s.trial_seeds(s.cells[1], "design:learned", 2, 1) == [
        s.c.seed + 100_000 + 70_000 + 2_000]


def test_parts_run_apart_and_joined_equal_one_run(tmp_path, inputs):
    whole = study(tmp_path / "whole", inputs)
    whole.run()
    whole.write()
    a, b = study(tmp_path / "a", inputs), study(tmp_path / "b", inputs)
    a.run(part=(0, 2))
    b.run(part=(1, 2))
    assert {k.split("|")[0] for k in a.state["records"]} == {"u00_h0.000", "normal_h0.015"}
    b.state["invocations"][0]["note"] = "part 1/2"
    b._save()
    assert a.absorb(tmp_path / "b" / "checkpoint.json") == 2
    assert [i.get("note") for i in a.state["invocations"]] == [None, "part 1/2"]
    assert a.absorb(tmp_path / "b" / "checkpoint.json") == 0  # each part's work once
    # a record of b's cell that a holds as its arm ran before (a design changed, b redid it)
    slot = next(k for k in b.state["records"] if "|nearest|" in k)
    fresh = a.state["records"][slot]
    a.state["records"][slot] = {**fresh, "spec": {"kind": "nearest", "rollouts": 2}}
    assert a.absorb(tmp_path / "b" / "checkpoint.json") == 1
    assert a.state["records"][slot] == fresh
    assert len(a.state["invocations"]) == 2
    a.write()
    for key in ("references", "gaits", "judged"):
        assert a.state[key].keys() == whole.state[key].keys()
    assert a.state["judged"] == whole.state["judged"]
    assert {k: v["recommended"] for k, v in a.state["records"].items()} == {
        k: v["recommended"] for k, v in whole.state["records"].items()}
    # the reference is the GA from scratch, judged on the cells' fresh seeds
    ref = whole.state["references"]["u00_h0.020"]
    assert ref["label"] == "GA from scratch" and (tmp_path / "whole" / "ga").is_dir()
    rows = list(csv.DictReader((tmp_path / "whole" / "rollouts.csv").open()))
    assert {r["method"] for r in rows} == {"ga_reference", "dcgait", "nearest"}
    assert {r["height"] for r in rows} == {"0.0", "0.02", "0.015"}
    labels = {r["label"] for r in rows if r["method"] == "nearest"}
    assert all(label.startswith("nearest library ") for label in labels)
    report = (tmp_path / "a" / "report.md").read_text()
    tables = report[report.index("## Per cell"):report.index("## Cost")]
    whole_report = (tmp_path / "whole" / "report.md").read_text()
    assert tables == whole_report[whole_report.index("## Per cell"):whole_report.index(
        "## Cost")]
    assert "| u00_h0.020 | test | unseen robot |" in report
    assert "| normal_h0.015 | test | new height |" in report
    # the README's block: a paragraph and a table per kind of cell
    readme = (tmp_path / "whole" / "readme.md").read_text()
    assert readme.count("| arm | 1 trial |") == 2, readme
    assert "**Adaptation to unseen robots** (`results/whole/`" in readme
    assert "**Adaptation at heights the library lacks** (`results/whole/`, `dcgait " \
           "adapt-transfer` with `study.new_heights`): 1 test cells (normal at 0.015 m)" in readme
    with pytest.raises(ValueError, match="another configuration"):
        study(tmp_path / "c", inputs, runs=2).absorb(tmp_path / "b" / "checkpoint.json")


def test_a_study_of_new_heights_alone_says_so(tmp_path, inputs):
    s = study(tmp_path, inputs, unseen_robots=0, checkpoints=[1], trials=1)
    s.run()
    s.write()
    assert [c.name for c in s.cells] == ["normal_h0.015"]
    report = (tmp_path / "report.md").read_text()
    assert "- Cells: presets at obstacle heights their library lacks, normal at 0.015 m;" \
           in report
    assert "| robot | symmetry |" not in report
    assert "dcgait's design was fixed (no cell of this study chose it)." \
           in report
    readme = (tmp_path / "readme.md").read_text()
    assert readme.startswith("**Adaptation at heights the library lacks**")
    assert "Adaptation to unseen robots" not in readme


def test_a_study_without_new_heights_grows_by_robots(tmp_path, inputs):
    first = study(tmp_path, inputs, new_heights={}, heights=[0.0])
    first.run()
    grown = study(tmp_path, inputs, new_heights={}, heights=[0.0], unseen_robots=2)
    assert [c.name for c in grown.cells] == ["u00_h0.000", "u01_h0.000"]
    assert torch.equal(grown.cells[0].robot.lengths(), first.cells[0].robot.lengths())
    assert grown.state["records"] == first.state["records"]  # kept, not redone
    # with presets at new heights, their cells would move: refused
    study(tmp_path / "h", inputs, heights=[0.0]).run()
    with pytest.raises(ValueError, match="differs in unseen_robots"):
        study(tmp_path / "h", inputs, heights=[0.0], unseen_robots=2)


def test_validation_robots_choose_the_design_after_every_test_cell(tmp_path, inputs):
    designs = {"learned": {"prior": "learned", "rollouts": 1},
               "start": {"prior": "learned", "rollouts": 2, "first": "start"}}
    plain = study(tmp_path / "plain", inputs, new_heights={}, heights=[0.0], designs=designs)
    plain.run()
    s = study(tmp_path / "plain", inputs, new_heights={}, heights=[0.0], designs=designs,
              validation_robots=1)
    # the test cell keeps its index (so its seeds) and its records; v00 comes after it
    assert [(c.name, c.index, c.split) for c in s.cells] == [
        ("u00_h0.000", 0, "test"), ("v00_h0.000", 1, "validation")]
    assert not torch.equal(s.cells[1].robot.lengths(), s.cells[0].robot.lengths())
    s.run()
    assert {k: v for k, v in s.state["records"].items() if k.startswith("u00")}.keys() >= \
        plain.state["records"].keys()
    # the validation cell ran both designs, no rival and no GA; the choice is over it
    assert {k for k in s.state["records"] if k.startswith("v00")} == {
        "v00_h0.000|design:learned|0", "v00_h0.000|design:start|0"}
    assert list(s.state["references"]) == ["u00_h0.000"]
    assert s.state["choice"]["cells"] == ["v00_h0.000"] and s.state["choice"]["at"] == [1]
    # with first: start, the nearest library gait is tried first and recommended before it
    start = s.state["records"]["v00_h0.000|design:start|0"]
    nearest, label = s.start_gait(s.cells[1])
    assert label.startswith("nearest library ")
    assert start["recommended"]["1"]["label"] == label
    assert start["recommended"]["1"]["used"] == 0
    assert s.state["gaits"][start["recommended"]["1"]["gait"]] == nearest.tolist()
    assert start["trials"][0]["source"] == "user"  # the loop's name for a gait it did not propose
    s.write()
    assert "1 validation robots drawn so with seed 8" in (tmp_path / "plain" /
                                                          "report.md").read_text()
    # more test robots would move the validation cells: refused
    with pytest.raises(ValueError, match="differs in unseen_robots"):
        study(tmp_path / "plain", inputs, new_heights={}, heights=[0.0], designs=designs,
              validation_robots=1, unseen_robots=2)


@pytest.mark.parametrize("change, key", [
    ({"unseen_robots": -1}, "unseen_robots"),
    ({"validation_robots": -1}, "validation_robots"),
    ({"validation_robots": 1, "validation_seed": 7}, "validation_seed"),  # the test robots'
    ({"heights": [0.5]}, "heights"),
    ({"ranges": {"coxa": [0.1, 0.05]}}, "ranges"),
    ({"symmetries": ["round"]}, "symmetries"),
    ({"new_heights": {"tall": [0.015]}}, "new_heights"),
    ({"robots": ["giant"]}, "robots"),
    ({"ga": {"population": 0}}, "ga"),
])
def test_a_bad_config_is_one_line_naming_its_key(change, key):
    with pytest.raises(ValueError, match=rf"^adapt_study\.{key}") as error:
        TransferStudyConfig.from_dict({**TINY, **change})
    assert "\n" not in str(error.value)


def test_the_job_refuses_a_bad_part_and_reproduce_runs_the_study_as_a_stage(tmp_path):
    from conftest import run

    bad = subprocess.run([sys.executable, "-m", "dcgait", "adapt-transfer", "part=2/2",
                          f"out={tmp_path / 'bad'}"], capture_output=True, text=True)
    assert bad.returncode != 0
    assert bad.stderr.strip().splitlines()[-1].endswith(
        "part='2/2': need i/n with 0 <= i < n, e.g. part=0/2")
    tiny = ["study.unseen_robots=1", "study.heights=[0.0]", "study.runs=1", "study.trials=1",
            "study.checkpoints=[1]", "study.fresh_rollouts=2", "study.arms=[nearest]",
            "sim.duration=0.5", "sim.startup=0.1", "sim.settle=0.05",
            *[f"ga.{k}={v}" for k, v in TINY_GA.items()]]
    done = run("reproduce.py", "stages=[adapt_transfer]",
               "adapt_transfer=[" + ",".join(f"'{o}'" for o in tiny) + "]",
               f"hydra.run.dir={tmp_path}")
    assert done.returncode == 0, done.stderr[-2000:]
    state = json.loads((tmp_path / "adapt_transfer" / "checkpoint.json").read_text())
    assert list(state["records"]) == ["u00_h0.000|nearest|0"]
    assert state["references"]["u00_h0.000"]["label"] == "GA from scratch"
    report = (tmp_path / "report.md").read_text()
    summary = (tmp_path / "adapt_transfer" / "readme.md").read_text().strip()
    assert "## Adaptation to unseen robots" in report and summary in report


def test_runs_of_other_robots_pool_into_one_claim(tmp_path, inputs):
    from dcgait.studies.adapt_transfer_report import write_pooled_report

    small = {"new_heights": {}, "heights": [0.0], "checkpoints": [1], "trials": 1}
    for name, seed in (("a", 7), ("b", 9), ("same", 7)):
        s = study(tmp_path / name, inputs, unseen_seed=seed, **small)
        s.run()
        s.write()
    a, b, pooled = tmp_path / "a", tmp_path / "b", tmp_path / "pooled"
    summary = write_pooled_report([a, b], pooled, {"test": True})
    report = (pooled / "report.md").read_text()
    assert "| `a` | 1 | 1 robots, seed 7 | – | `learned` | fixed |" in report
    assert "| `b` | 1 | 1 robots, seed 9 |" in report
    assert summary["effects"]["unseen robot|nearest|1"]["n"] == 2
    # the per-cell differences pooled are each run's own
    own = [json.loads((p / "checkpoint.json").read_text()) for p in (a, b)]
    assert summary["effects"]["unseen robot|ga_reference|1"]["mean"] == pytest.approx(
        sum(statistics.mean(
            statistics.median(s["judged"][f"u00_h0.000|{r['recommended']['1']['gait']}"]
                              ["reward"]) for k, r in s["records"].items()
            if k.startswith("u00_h0.000|design:learned|"))
            - s["references"]["u00_h0.000"]["fresh_median"] for s in own) / 2)
    readme = (pooled / "readme.md").read_text()
    assert readme.startswith("**Adaptation to unseen robots, the runs `a` and `b` pooled** "
                             "(`results/pooled/`, `python scripts/pool_transfer.py`): 2 test "
                             "cells (2 robots no library holds")
    assert json.loads((pooled / "provenance.json").read_text())["studies"].keys() == {"a", "b"}
    with pytest.raises(ValueError, match="same unseen_seed"):
        write_pooled_report([a, tmp_path / "same"], pooled, {})
    state = json.loads((b / "checkpoint.json").read_text())
    state["config"]["runs"] = 2
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "checkpoint.json").write_text(json.dumps(state))
    (tmp_path / "other" / "rollouts.csv").write_text((b / "rollouts.csv").read_text())
    with pytest.raises(ValueError, match="has runs=2"):
        write_pooled_report([a, tmp_path / "other"], pooled, {})
    state["config"]["runs"] = s.c.runs
    state["config"]["ga"] = {**state["config"]["ga"], "generations": 2}  # another reference
    (tmp_path / "other" / "checkpoint.json").write_text(json.dumps(state))
    with pytest.raises(ValueError, match="has ga="):
        write_pooled_report([a, tmp_path / "other"], pooled, {})
    with pytest.raises(FileNotFoundError, match="checkpoint.json is missing"):
        write_pooled_report([a, tmp_path / "none"], pooled, {})
    from conftest import run

    done = run("pool_transfer.py", f"studies=[{a}]", f"out={tmp_path / 'x'}",
               f"hydra.run.dir={tmp_path}")
    assert done.returncode != 0
    assert done.stderr.strip().splitlines()[-1].endswith("need two runs or more to pool")
