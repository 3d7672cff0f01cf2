"""MAP-Elites repertoire: real PyBullet rollouts on tiny budgets (dcgait.repertoire)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from dcgait.cpg import param_bounds
from dcgait.evaluators import SerialEvaluator
from dcgait.repertoire import (
    FRESH_SEED_BASE,
    ROLLOUT_SEED_BASE,
    MapElites,
    Repertoire,
    RepertoireConfig,
    RepertoireError,
)
from dcgait.robot import Morphology
from dcgait.sim import SimConfig, Terrain

ROOT = Path(__file__).resolve().parent.parent
# three iterations of 2 x 4 proposals; every first-iteration proposal is confirmed (3 rollouts)
TINY = RepertoireConfig(rollouts=45, cells=30, samples=1000, batch_size=4, checkpoint_every=1)


class SeedRecorder(SerialEvaluator):
    """A serial evaluator that records its rollout seeds and, past ``stop_after`` rollouts,
    is interrupted as a killed build would be."""

    def __init__(self, stop_after: int | None = None) -> None:
        super().__init__(SimConfig())
        self.seeds: list[int] = []
        self.stop_after = stop_after

    def evaluate_descriptors(self, morphology, terrain, params, seeds):
        if self.stop_after is not None and len(self.seeds) >= self.stop_after:
            raise KeyboardInterrupt
        self.seeds += seeds
        return super().evaluate_descriptors(morphology, terrain, params, seeds)


def build(tmp: Path, evaluator: SerialEvaluator, config: RepertoireConfig = TINY,
          ) -> MapElites:
    return MapElites(evaluator, Morphology.preset("normal"), Terrain(), config,
                     checkpoint=tmp / "checkpoint.npz", log_dir=tmp / "tb",
                     output=tmp / "repertoire.npz", provenance={"config": {"test": True}})


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("repertoire")
    evaluator = SeedRecorder()
    repertoire = build(tmp, evaluator).run(progress=False)
    return tmp, repertoire, evaluator.seeds


def assert_same(a: Repertoire, b: Repertoire) -> None:
    for key in ("params", "descriptors", "rewards", "rollouts", "cells", "centroids"):
        assert torch.equal(getattr(a, key), getattr(b, key)), key


def test_a_tiny_build_fills_cells_with_confirmed_elites_inside_them(built):
    _, rep, seeds = built
    assert 3 <= len(rep) <= TINY.cells and rep.coverage == len(rep) / TINY.cells
    nearest = torch.cdist(rep.descriptors, rep.centroids).argmin(dim=1)
    assert torch.equal(nearest, rep.cells)
    assert len(set(rep.cells.tolist())) == len(rep)
    lo, hi = param_bounds(torch.float64)
    assert ((rep.params >= lo) & (rep.params <= hi)).all()
    # an elite is never one rollout: every insertion was confirmed
    assert (rep.rollouts == TINY.confirm_rollouts).all()
    build_summary = rep.provenance["build"]
    assert build_summary["rollouts_spent"] == len(seeds) >= TINY.rollouts
    assert build_summary["finished"] and rep.provenance["config"] == {"test": True}
    assert rep.qd_score() == pytest.approx(float((rep.rewards + 1.0).sum()))
    # every rollout its own seed, all in the build's range and apart from the fresh ones
    assert len(set(seeds)) == len(seeds)
    assert all(ROLLOUT_SEED_BASE <= s < FRESH_SEED_BASE for s in seeds)


def test_best_and_nearest(built):
    _, rep, _ = built
    best = rep.best(3)
    assert best.tolist() == torch.argsort(rep.rewards, descending=True)[:3].tolist()
    assert torch.equal(rep.nearest(rep.descriptors), torch.arange(len(rep)))
    assert int(rep.nearest(rep.descriptors[1] + 1e-9)) == 1
    with pytest.raises(ValueError, match="descriptor: expected 6"):
        rep.nearest([0.5, 0.5])


def test_resumed_after_an_interruption_equals_an_uninterrupted_build(built, tmp_path):
    _, uninterrupted, _ = built
    with pytest.raises(KeyboardInterrupt):
        build(tmp_path, SeedRecorder(stop_after=30)).run(progress=False)
    assert (tmp_path / "checkpoint.npz").exists()
    resumed = build(tmp_path, SeedRecorder()).run(progress=False)
    assert_same(resumed, uninterrupted)
    assert resumed.provenance["build"]["rollouts_spent"] == \
        uninterrupted.provenance["build"]["rollouts_spent"]
    # a finished build's budget raised: it goes on from where it stopped, to the map a
    # build of that budget in one go makes
    larger = RepertoireConfig(**{**TINY.to_dict(), "rollouts": 60})
    extended = build(tmp_path, SeedRecorder(), larger).run(progress=False)
    assert extended.provenance["build"]["rollouts_spent"] >= 60 and \
        len(extended) >= len(uninterrupted)
    assert_same(extended, build(tmp_path / "one_go", SeedRecorder(), larger).run(progress=False))


def test_a_checkpoint_of_other_settings_is_refused_in_one_line(built, tmp_path):
    tmp, _, _ = built
    other = RepertoireConfig(**{**TINY.to_dict(), "sigma": 0.2})
    run = MapElites(SerialEvaluator(), Morphology.preset("normal"), Terrain(), other,
                    checkpoint=tmp / "checkpoint.npz")
    with pytest.raises(ValueError, match=r"repertoire.sigma=0.1, not 0.2") as e:
        run.run(progress=False)
    assert "\n" not in str(e.value)
    tall = MapElites(SerialEvaluator(), Morphology.preset("tall"), Terrain(), TINY,
                     checkpoint=tmp / "checkpoint.npz")
    with pytest.raises(ValueError, match="robot normal"):
        tall.run(progress=False)


def test_save_load_round_trip(built, tmp_path):
    tmp, rep, _ = built
    loaded = Repertoire.load(tmp / "repertoire.npz")  # written by the build itself
    assert_same(loaded, rep)
    assert loaded.robot == "normal" and loaded.obstacle_height == 0.0
    assert loaded.provenance == rep.provenance
    rep.save(tmp_path / "again.npz")
    assert_same(Repertoire.load(tmp_path / "again.npz"), rep)


def malformed(arrays: dict, key: str):
    a = dict(arrays)
    if key == "missing":
        del a["rewards"]
    elif key == "shape":
        a["params"] = a["params"][:, :47]
    elif key == "range":
        a["params"] = a["params"].copy()
        a["params"][0, 0] = 9.0
    elif key == "cell":
        a["cells"] = np.roll(a["cells"], 1)
    elif key == "nan":
        a["rewards"] = a["rewards"].copy()
        a["rewards"][0] = np.nan
    elif key == "meta":
        a["meta"] = np.array("{")
    elif key == "format":
        a["format"] = np.array("something.else")
    return a


@pytest.mark.parametrize("key, field", [
    ("missing", "'rewards' is missing"), ("shape", "'params': expected floats of shape"),
    ("range", "'params': elite 0 is outside"), ("cell", "field 'cells'"),
    ("nan", "'rewards' holds a non-finite"), ("meta", "field 'meta'"),
    ("format", "field 'format'")])
def test_a_malformed_file_is_refused_in_one_line_naming_the_field(built, tmp_path, key, field):
    _, rep, _ = built
    path = tmp_path / "bad.npz"
    np.savez_compressed(path, **malformed(rep.arrays(), key))
    with pytest.raises(RepertoireError) as e:
        Repertoire.load(path)
    assert field in str(e.value) and "\n" not in str(e.value) and str(path) in str(e.value)


def test_a_file_that_is_not_a_repertoire_is_refused_in_one_line(tmp_path):
    path = tmp_path / "cut.npz"
    path.write_bytes(b"PK\x03\x04 not a zip")
    with pytest.raises(RepertoireError, match="not a readable .npz") as e:
        Repertoire.load(path)
    assert "\n" not in str(e.value)
    with pytest.raises(RepertoireError, match="no such file"):
        Repertoire.load(tmp_path / "absent.npz")


def test_tensorboard_holds_coverage_and_qd_score(built):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    tmp, rep, _ = built
    events = EventAccumulator(str(tmp / "tb"))
    events.Reload()
    tags = events.Tags()["scalars"]
    for tag in ("coverage", "qd_score", "best_reward", "mean_reward", "confirmed_fraction"):
        assert f"repertoire/{tag}" in tags
    coverage = events.Scalars("repertoire/coverage")
    assert coverage[-1].value == pytest.approx(rep.coverage)
    assert coverage[-1].step == rep.provenance["build"]["rollouts_spent"]
    assert events.Scalars("repertoire/qd_score")[-1].value == pytest.approx(rep.qd_score(),
                                                                            rel=1e-6)
    assert [s.value for s in coverage] == sorted(s.value for s in coverage)  # elitist


@pytest.mark.parametrize("key, value", [("cells", 1), ("confirm_rollouts", 0), ("seed", 9),
                                        ("rollouts", 0), ("sigma", 0.0)])
def test_bad_settings_are_one_line_naming_the_key(key, value):
    with pytest.raises(ValueError, match=f"repertoire.{key}={value}") as e:
        RepertoireConfig(**{key: value})
    assert "\n" not in str(e.value)


def test_the_job_builds_a_repertoire_at_the_given_path(tmp_path):
    path = tmp_path / "mine.npz"
    run = subprocess.run(
        [sys.executable, "-m", "dcgait", "build-repertoire", "repertoire=tiny",
         "repertoire.rollouts=12", "evaluator=serial", f"path={path}",
         f"hydra.run.dir={tmp_path / 'run'}"], cwd=tmp_path, capture_output=True, text=True,
        timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]
    rep = Repertoire.load(path)
    assert len(rep) >= 1 and rep.provenance["config"]["repertoire"]["rollouts"] == 12
    assert Path(f"{path}.checkpoint.npz").exists() and Path(f"{path}.tensorboard").is_dir()
    bad = subprocess.run(
        [sys.executable, "-m", "dcgait", "build-repertoire", "repertoire.cells=1",
         f"path={path}", f"hydra.run.dir={tmp_path / 'run2'}"], cwd=tmp_path,
        capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and bad.stderr.strip().splitlines() == [
        "error: repertoire.cells=1: expected in [2, samples]"]


def test_the_report_draws_the_figure_and_judges_on_fresh_seeds(built, tmp_path):
    tmp, rep, _ = built
    # a damage set of one condition, each part of the ceiling as small as it goes
    one = tmp_path / "one.yaml"
    one.write_text("robots: [normal]\nconditions: [{name: LM_missing, faults: [LM:missing]}]\n")
    damage = [f"damage.set={one}", "damage.candidates=2", "damage.screen_rollouts=1",
              "damage.choose_from=1", "damage.choice_rollouts=1", "damage.fresh_rollouts=2",
              f"damage.checkpoint={tmp_path / 'ceiling.json'}"]
    run = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "repertoire_report.py"),
         f"path={tmp / 'repertoire.npz'}", f"out={tmp_path}", "evaluator=serial",
         "choose_from=2", "choice_rollouts=1", "fresh_rollouts=2", "walk_candidates=2",
         "walk_rollouts=1", *damage, f"hydra.run.dir={tmp_path / 'run'}"], cwd=tmp_path,
        capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]
    ceiling = json.loads((tmp_path / "report_normal.json").read_text())["damage"]
    assert [r["condition"] for r in ceiling["conditions"]] == ["normal_LM_missing"]
    assert ceiling["conditions"][0]["rollouts"] == 2 + 1 + 2 * 2
    assert "## Damage ceiling" in (tmp_path / "report_normal.md").read_text()
    assert (tmp_path / "repertoire_normal.png").stat().st_size > 10_000
    report = json.loads((tmp_path / "report_normal.json").read_text())
    assert report["build"] == rep.provenance["build"]
    judged = report["judged"]
    assert judged["best_elite"]["index"] in rep.best(2).tolist()
    assert judged["library_gait"]["id"].startswith("normal_h0.000")
    assert judged["fresh_seeds"] == [FRESH_SEED_BASE, 2] and judged["walkers"]["candidates"] == 2
    assert "coverage" in (tmp_path / "report_normal.md").read_text()


@pytest.mark.parametrize("robot", ["normal", "tall"])
def test_the_shipped_repertoires_load(robot):
    import dcgait

    rep = dcgait.Repertoire.shipped(robot)
    assert rep.robot == robot and len(rep) >= 100 and (rep.rollouts >= 3).all()
    assert rep.provenance["build"]["rollouts_spent"] >= 4000
    assert rep.provenance["config"]["repertoire"] == rep.provenance["repertoire"]
