"""Tests of dcgait.studies.beyond and the expanded jobs (library, model, evaluation) end to end."""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch
import yaml
from conftest import FAST, SAMPLED, SMALL_DAMAGE, _damaged_library, run, synthetic_library

from dcgait.factor_graph import FactorGraph, save_checkpoint
from dcgait.features import Discretization, FeatureSpec
from dcgait.library import BehaviorLibrary, Example
from dcgait.plans import sampled_plan
from dcgait.robot import PRESETS
from dcgait.studies.beyond import BeyondConfig, BeyondStudy, comparisons
from dcgait.studies.beyond_report import report
from dcgait.studies.stats import summarize
from dcgait.training import LabelledSet, train

TINY_PLAN = {**SAMPLED, "robots": 2, "heights_per_robot": 1, "damaged": 2,
             "heights": [0.0, 0.02]}


# -- building the expanded library --------------------------------------------------------


def test_build_library_over_sampled_and_damaged_robots_resumes(tmp_path):
    lib = tmp_path / "expanded.json"
    args = ["library=expanded", "ga=tiny", f"library.path={lib}",
            f"library.checkpoint_dir={tmp_path}/ck", "library.sampled.robots=2",
            "library.sampled.heights_per_robot=1", "library.sampled.damaged=2",
            "library.sampled.heights=[0.0,0.02]", *FAST]
    out = run("build_library.py", *args, f"hydra.run.dir={tmp_path}/a")
    assert out.returncode == 0, out.stderr[-2000:]
    library = BehaviorLibrary.load(lib)
    expected = [(r.name, h, s) for r, h, s in sampled_plan(TINY_PLAN)]
    assert [(ex.morphology.name, ex.obstacle_height, ex.seed) for ex in library] == expected
    plan = {r.name: r for r, _, _ in sampled_plan(TINY_PLAN)}
    assert all(ex.morphology == plan[ex.morphology.name] for ex in library)
    assert sum(bool(ex.morphology.faults) for ex in library) == 2
    assert library[0].ga["population"] == 4  # ga=tiny overrides the expanded GA
    assert "4 of 4 entries done" in run("build_library.py", *args,
                                        f"hydra.run.dir={tmp_path}/b").stdout


def test_a_cluster_shard_builds_every_shards_th_entry(tmp_path):
    lib = tmp_path / "shard.json"
    out = run("build_library.py", "library=expanded", "ga=tiny", f"library.path={lib}",
              f"library.checkpoint_dir={tmp_path}/ck", "library.sampled.robots=2",
              "library.sampled.heights_per_robot=1", "library.sampled.damaged=2",
              "library.sampled.heights=[0.0,0.02]", "library.shards=2", "library.shard=1",
              f"hydra.run.dir={tmp_path}/a", *FAST)
    assert out.returncode == 0, out.stderr[-2000:]
    assert [ex.seed for ex in BehaviorLibrary.load(lib)] == [1, 3]
    bad = run("build_library.py", "library.shards=2", "library.shard=2",
              f"library.path={lib}", f"hydra.run.dir={tmp_path}/b", *FAST)
    assert bad.returncode != 0 and "need 0 <= shard < shards" in bad.stderr


def test_the_expanded_library_selects_the_expanded_ga():
    out = run("build_library.py", "library=expanded", "--cfg", "job")
    cfg = yaml.safe_load(out.stdout)
    assert cfg["ga"]["population"] == 20 and cfg["ga"]["generations"] == 6
    # a build writes beside the user, under the library's own name
    assert cfg["library"]["file"] == "library_expanded.json"
    assert cfg["library"]["path"] == "${hydra:runtime.cwd}/${library.file}"


# -- the expanded model: several library files, damage features, infer.py damage=... --------


@pytest.fixture(scope="module")
def expanded(tmp_path_factory):
    """A paper-like library (normal, tall at 0 and 0.03 m) and an 'expanded' one with damaged
    robots; a damage-blind and a damage-aware small model."""
    out = tmp_path_factory.mktemp("expanded")
    paper = synthetic_library(20, seed=4, robots=(PRESETS["normal"], PRESETS["tall"]))
    for name in ("normal", "tall"):
        ex = paper.select(name)[0]
        for height in (0.0, 0.03):
            paper.add(Example(f"{name}_h{height:.3f}_fixed", "walk",
                              {"obstacle_height": height}, ex.morphology, ex.params, 0.1))
    paper.save(out / "paper.json")
    _damaged_library(30, seed=5).save(out / "expanded.json")
    small = {k: v for k, v in SMALL_DAMAGE.items()}
    small["context"] = {k: v for k, v in small["context"].items() if k != "damage"}
    for name, spec_doc, files in (("paper", small, ["paper.json"]),
                                  ("expanded", SMALL_DAMAGE, ["paper.json", "expanded.json"])):
        spec = FeatureSpec(spec_doc)
        examples = sum((list(BehaviorLibrary.load(out / f)) for f in files), [])
        model, _ = train(FactorGraph(spec), LabelledSet.from_library(
            examples, spec, Discretization(spec.levels)), {"epochs": 200, "lr": 0.05}, seed=0)
        save_checkpoint(out / f"{name}.pt", model, {"t": name})
    return out


def test_train_on_several_library_files_with_damage_features(expanded, tmp_path):
    out = run("train.py", "--config-name", "train_expanded",
              f"library.path={expanded / 'paper.json'}",
              f"extra_libraries=[{expanded / 'expanded.json'}]", "train.epochs=5",
              f"hydra.run.dir={tmp_path}")
    assert out.returncode == 0, out.stderr[-2000:]
    assert "54 examples" in out.stdout and "x 366 =" in out.stdout
    from dcgait.factor_graph import load_checkpoint

    model, record = load_checkpoint(tmp_path / "model.pt")
    assert model.spec.damage_thresholds["torque"] == (0.0, 0.02, 0.04, 0.06)
    assert record["extra_libraries"] == [str((expanded / "expanded.json").resolve())]
    twice = run("train.py", f"library.path={expanded / 'paper.json'}",
                f"extra_libraries=[{expanded / 'paper.json'}]", f"hydra.run.dir={tmp_path}/x")
    assert twice.returncode != 0 and "Traceback" not in twice.stderr
    assert "are already in another library file" in twice.stderr


def test_the_expanded_model_is_trained_on_first_use(expanded, tmp_path):
    from dcgait.factor_graph import load_checkpoint
    from dcgait.registry import expanded_model

    target = tmp_path / "data" / "model_expanded.pt"
    extra = tmp_path / "extra.json"
    extra.write_bytes((expanded / "expanded.json").read_bytes())
    data = [f"library.path={expanded / 'paper.json'}", f"extra_libraries=[{extra}]",
            "train.epochs=5"]
    assert expanded_model(target, *data) == target
    model, record = load_checkpoint(target)
    assert model.spec.damage_thresholds["torque"] == (0.0, 0.02, 0.04, 0.06)
    assert set(record["library_sha256"]) == {str((expanded / "paper.json").resolve()),
                                             str(extra.resolve())}
    stamp = target.stat().st_mtime_ns
    assert expanded_model(target, *data) == target and target.stat().st_mtime_ns == stamp
    assert [p.name for p in target.parent.iterdir()] == ["model_expanded.pt"]
    # a library it learned from changes: the model is stale and is retrained
    shorter = BehaviorLibrary.load(extra)
    shorter.examples = shorter.examples[:-1]
    shorter.save(extra)
    assert expanded_model(target, *data) == target and target.stat().st_mtime_ns != stamp
    assert load_checkpoint(target)[1]["library_sha256"][str(extra.resolve())] != \
        record["library_sha256"][str(extra.resolve())]
    with pytest.raises(ValueError, match="training the expanded model failed"):
        expanded_model(tmp_path / "other.pt", f"library.path={tmp_path / 'none.json'}")
    assert not (tmp_path / "other.pt").exists()



def test_a_cached_model_of_another_clone_of_the_same_libraries_is_not_stale(tmp_path):
    from dcgait.provenance import file_sha256
    from dcgait.registry import ADAPTED_LIBRARY, DEFAULT_LIBRARY, EXPANDED_LIBRARY, stale

    clone = tmp_path / "clone"
    clone.mkdir()
    copies = []
    for library in (DEFAULT_LIBRARY, EXPANDED_LIBRARY, ADAPTED_LIBRARY):
        copies.append(clone / library.name)
        copies[-1].write_bytes(library.read_bytes())
    digests = {str(c): file_sha256(c) for c in copies}
    cached = tmp_path / "model_expanded.pt"
    torch.save({"provenance": {"library_sha256": digests}}, cached)
    assert stale(cached, expect_shipped=True) is None
    for copy in copies:  # the other clone deleted: the same content is still learned
        copy.unlink()
    assert stale(cached, expect_shipped=True) is None
    torch.save({"provenance": {"library_sha256": dict(list(digests.items())[:2])}}, cached)
    assert stale(cached, expect_shipped=True) == f"it did not learn from ['{copies[2].name}']"
    torch.save({"provenance": {"library_sha256": {**digests, "other.json": "0" * 64}}}, cached)
    assert stale(cached, expect_shipped=True) == "it learned from other libraries too"


def test_infer_with_a_failed_joint(expanded, tmp_path):
    out = run("infer.py", f"checkpoint={expanded / 'expanded.pt'}", "search.rollouts=1",
              "damage=[LM.femur:locked:0.6]", f"hydra.run.dir={tmp_path}", *FAST)
    assert out.returncode == 0, out.stderr[-2000:]
    doc = json.loads((tmp_path / "beams.json").read_text())
    assert doc["robot"]["faults"] == [{"leg": "LM", "joint": "femur", "locked": 0.6}]
    # the damage rule of the synthetic library: the locked leg swings wide (a at level 18)
    assert all(b["levels"][8] == 18 for b in doc["beams"][:1])
    assert "hint: search=adapt" in out.stdout


@pytest.mark.parametrize("override,message", [
    ("damage=[LM.knee:locked:0.1]", "error: damage.joint='knee' of leg LM"),
    ("damage=[LM.femur:locked:3]", "error: damage LM.femur: locked=3.0 is not an angle"),
    ("damage=[LM.femur:locked:0.1,LM.femur:torque:0.5]", "LM.femur has more than one fault"),
])
def test_infer_rejects_a_bad_damage_with_one_line(expanded, tmp_path, override, message):
    out = run("infer.py", f"checkpoint={expanded / 'expanded.pt'}", override,
              f"hydra.run.dir={tmp_path}", *FAST)
    assert out.returncode != 0 and "Traceback" not in out.stderr
    assert message in out.stderr


def test_infer_refuses_damage_with_a_model_blind_to_it(expanded, tmp_path):
    out = run("infer.py", f"checkpoint={expanded / 'paper.pt'}", "damage=[LM.femur:locked:0.6]",
              f"hydra.run.dir={tmp_path}", *FAST)
    assert out.returncode != 0 and "has no damage features" in out.stderr


# -- the evaluation ------------------------------------------------------------------------


def test_reproduce_beyond_quick_writes_every_artifact(expanded, tmp_path):
    args = ["stages=[beyond]", "beyond=quick", f"library.path={expanded / 'paper.json'}",
            f"checkpoint={expanded / 'paper.pt'}",
            f"expanded_library_files=[{expanded / 'expanded.json'}]",
            f"expanded_checkpoint={expanded / 'expanded.pt'}",
            f"cache={tmp_path / 'cache' / 'ga.json'}", *FAST]
    out = run("reproduce.py", *args, f"hydra.run.dir={tmp_path}")
    assert out.returncode == 0, out.stderr[-2000:]
    # every finished cell is kept: a second run resumes from them (a marked reward shows it)
    cells = tmp_path / "cache" / "beyond_cells.json"
    doc = json.loads(cells.read_text())
    assert len(doc["cells"]) == 2
    first = next(iter(doc["cells"].values()))["rows"][0]
    first["reward"] = 123.0
    cells.write_text(json.dumps(doc))
    again = run("reproduce.py", *args, f"hydra.run.dir={tmp_path / 'again'}")
    assert again.returncode == 0, again.stderr[-2000:]
    assert "123.0" in (tmp_path / "again" / "beyond_rollouts.csv").read_text()
    # other settings are other cells: nothing reused
    other = run("reproduce.py", *args, "beyond.seed=3000000", f"hydra.run.dir={tmp_path / 'o'}")
    assert other.returncode == 0, other.stderr[-2000:]
    assert "123.0" not in (tmp_path / "o" / "beyond_rollouts.csv").read_text()
    with (tmp_path / "beyond_rollouts.csv").open() as f:
        rows = list(csv.DictReader(f))
    unseen = [r for r in rows if r["case"] == "unseen" and r["phase"] == "protocol"]
    damaged = [r for r in rows if r["case"] == "damaged" and r["phase"] == "protocol"]
    # unseen: (GA 1 + snapped 1 + 2 models x 2 + retrieval 2 + context-free 2 + random 2)
    # x 2 rollouts; damaged: (intact 1 + intact GA 1 + GA 1 + snapped 1 + 3 x 2 beams + 2 +
    # 2 + 2) x 2; each screened method (3 unseen, 4 damaged): 3 proposals x 1 rollout + the
    # 2 best x 2
    assert len(unseen) == 24 + 3 * 7 and len(damaged) == 32 + 4 * 7
    # and every method's kept gait on 2 fresh seeds
    fresh = [r for r in rows if r["phase"] == "fresh"]
    assert len(fresh) == 2 * (7 + 3 + 10 + 4) and {int(r["seed"]) for r in fresh} == {
        2000200, 2000201}
    screened = [r for r in damaged if r["method"] == "adapt_gm_expanded"]
    kept = [r for r in screened if r["chosen"] == "True"]
    # the kept proposal was screened (seed 2000100) and confirmed (the protocol's seeds)
    assert sorted(int(r["seed"]) for r in kept) == [2000000, 2000001, 2000100]
    assert {int(r["seed"]) for r in screened} == {2000000, 2000001, 2000100}
    for r in fresh:
        kept = {x["candidate"] for x in rows if x["chosen"] == "True"
                and x["phase"] == "protocol"
                and (x["robot"], x["height"], x["method"]) == (r["robot"], r["height"],
                                                                r["method"])}
        assert kept == {r["candidate"]}
    assert {r["method"] for r in damaged} == {
        "intact", "intact_ga", "ga", "ga_snapped", "gm_expanded", "gm_expanded_blind",
        "gm_paper", "retrieval", "context_free", "random", "adapt_gm_expanded",
        "adapt_gm_expanded_blind", "adapt_gm_paper", "adapt_random"}
    # the GA and its gait snapped to the grid are one candidate each
    ga, snapped = ({r["method"]: r for r in rows if r["case"] == "unseen"}[m]
                   for m in ("ga", "ga_snapped"))
    assert ga["candidate"] == snapped["candidate"] == "0"
    with (tmp_path / "beyond_tests.csv").open() as f:
        tested = list(csv.DictReader(f))
    pairs = {(t["case"], t["method"], t["baseline"]) for t in tested}
    assert {("unseen", "gm_expanded", r) for r in ("retrieval", "random", "context_free",
                                                   "ga", "ga_snapped", "gm_paper")} <= pairs
    assert ("damaged", "gm_expanded", "intact") in pairs
    assert all(0 <= float(t["holm_p"]) <= 1 and int(t["n"]) == 2 for t in tested)
    for name in ("beyond_unseen.png", "beyond_damaged.png", "beyond_efficiency.png",
                 "beyond_unseen_adapt.png", "beyond_damaged_adapt.png",
                 "beyond_efficiency.csv", "beyond_tests.csv", "report.md"):
        assert (tmp_path / name).stat().st_size > 0, name
    text = (tmp_path / "report.md").read_text()
    assert "Unseen robots and heights" in text and "Robots with a failed joint" in text
    assert "2 rollouts on seeds no choice saw (from 2000200)" in text
    assert "| graphical model, expanded library | retrieval (nearest library gaits) | 1 |" in text
    assert "| graphical model, expanded library, screened | intact robot's gait (expanded " \
           "model) | 1 |" in text
    assert "3 proposals per method" in text and "7 rollouts per method (the protocol: 4)" \
        in text
    assert "cannot declare a significant win" in text
    assert "## Figs. 5-6" not in text  # the paper stage did not run


def test_reproduce_rejects_an_unknown_stage(tmp_path):
    out = run("reproduce.py", "stages=[paper,fig9]", f"hydra.run.dir={tmp_path}")
    assert out.returncode != 0 and "Traceback" not in out.stderr
    assert ("stages=['paper', 'fig9']: choose from ['paper', 'heights', 'beyond', 'ceiling', "
            "'adapt', 'adapt_transfer']" in out.stderr)


def test_a_test_cell_inside_a_library_is_refused(expanded):
    paper = BehaviorLibrary.load(expanded / "paper.json")
    robot = paper[0].morphology
    config = BeyondConfig(robots=(robot.to_dict(),), heights=(paper[0].obstacle_height,))
    from dcgait.factor_graph import load_checkpoint

    models = {m: load_checkpoint(expanded / f"{m.split('_')[1]}.pt")[0]
              for m in ("gm_paper", "gm_expanded")}
    with pytest.raises(ValueError, match="is in a library, so it is not unseen"):
        BeyondStudy(models, paper, BehaviorLibrary.load(expanded / "expanded.json"), None, config)
    missing = BeyondConfig(damaged=({"name": "x", "base": "normal",
                                     "faults": ["LM.femur:locked:0.1"]},),
                           damaged_heights=(0.1,))
    with pytest.raises(ValueError, match="has no normal gait at 0.1 m"):
        BeyondStudy(models, paper, BehaviorLibrary(), None, missing)


def test_the_report_tests_each_model_against_its_rivals_cell_by_cell():
    rows = []
    offsets = {"gm_expanded": 0.1, "gm_paper": -0.05, "retrieval": 0.0, "random": -0.2,
               "context_free": -0.1, "ga": 0.3, "ga_snapped": 0.25}
    for robot, height in (("a", 0.005), ("a", 0.025)):
        for method, offset in offsets.items():
            for phase, shift in (("protocol", 0.05), ("fresh", 0.0)):
                # per seed luck shared by every method: a paired test sees the offsets alone
                rows += [{"case": "unseen", "method": method, "robot": robot,
                          "height": height, "phase": phase, "candidate": 0, "chosen": True,
                          "seed": s, "reward": 0.3 + offset + shift + 0.1 * ((s * 7) % 5)
                          + 0.001 * s * (method == "gm_expanded")} for s in range(12)]
    config = BeyondConfig(fresh_rollouts=12)
    tested = comparisons(config, rows)
    by = {(t["method"], t["baseline"], t["height"]): t for t in tested}
    assert by[("gm_expanded", "retrieval", 0.005)]["win"]
    assert by[("gm_expanded", "ga", 0.025)]["loss"]
    assert by[("gm_paper", "random", 0.025)]["win"] and not by[("gm_paper", "retrieval",
                                                                0.005)]["win"]
    lines = "\n".join(report(config, rows, summarize(rows, 50, phase="fresh"), [], tested))
    assert "| graphical model, expanded library | retrieval (nearest library gaits) | 2 | 2 | " \
           "0 | 2 |" in lines
    assert "| graphical model, expanded library | GA from scratch | 2 | 0 | 2 | 0 |" in lines
    assert "| a | 0.005 | +0.1" in lines  # cell by cell: the paired difference from retrieval
    assert "graphical model, expanded library +0.050" in lines  # the protocol's optimism
    assert "can declare a significant win" in lines


@pytest.mark.parametrize("budget,message", [
    ({"proposals": 16, "keep": 4},
     "beyond.screen: expected keys proposals, screen_rollouts, keep"),
    ({"proposals": 16, "screen_rollouts": 0, "keep": 4}, "beyond.screen.screen_rollouts=0"),
    ({"proposals": 4, "screen_rollouts": 2, "keep": 5}, "beyond.screen.keep=5 is more than"),
])
def test_a_bad_screening_budget_names_the_key(budget, message):
    with pytest.raises(ValueError, match=message):
        BeyondConfig(screen=budget)


def test_screened_methods_run_only_with_a_screening_budget():
    assert "adapt_gm_expanded" not in BeyondConfig().methods("damaged")
    methods = BeyondConfig(screen={"proposals": 4, "screen_rollouts": 1, "keep": 2}).methods(
        "damaged")
    assert methods[-4:] == ("adapt_gm_expanded", "adapt_gm_expanded_blind", "adapt_gm_paper",
                            "adapt_random")


def test_the_expanded_model_lives_in_the_users_folder_never_in_the_package(tmp_path):
    import dcgait

    code = "from dcgait.registry import EXPANDED_MODEL; print(EXPANDED_MODEL)"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env={**os.environ, "DCGAIT_HOME": str(tmp_path)}, check=True)
    assert done.stdout.strip() == str(tmp_path / "model_expanded.pt")
    from dcgait.registry import EXPANDED_MODEL

    assert Path(dcgait.__file__).parent not in EXPANDED_MODEL.parents
