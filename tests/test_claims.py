"""The one effect statistic, the claims generated from the committed runs, the ceiling
cross-fitted, and the documented smoke run."""

from __future__ import annotations

import itertools
import math
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest
from conftest import FAST, REPO, run

from dcgait.studies.claims import (
    DOCUMENTS,
    MARKER,
    choose_variant,
    claims,
    crossfit_ceiling,
    fill,
    job_reference,
    marked,
    studies,
)
from dcgait.studies.stats import compare, effect, mde


def _rows(method: str, robot: str, height: float, rewards, first_seed: int = 0) -> list[dict]:
    return [{"method": method, "robot": robot, "height": height, "phase": "fresh",
             "chosen": True, "seed": first_seed + k, "reward": float(r)}
            for k, r in enumerate(rewards)]


def test_the_effect_is_the_mean_paired_difference_with_its_ci_and_mde():
    rng = np.random.default_rng(0)
    diffs = rng.normal(0.3, 0.2, 40)
    e = effect(diffs, resamples=500)
    assert e.mean == pytest.approx(diffs.mean())
    assert e.low < e.mean < e.high and e.low > 0
    assert e.verdict() == "beats" and e.n == 40 and e.higher + e.lower == 40
    # 80 % power at alpha 0.05: about 2.8 standard errors for large n (z 1.96 + 0.84)
    assert e.mde == pytest.approx(2.8 * diffs.std(ddof=1) / math.sqrt(40), rel=0.05)
    assert mde(1.0, 12) > mde(1.0, 48) > mde(1.0, 200)
    assert math.isinf(mde(0.0, 12)) and math.isinf(mde(1.0, 1))
    assert effect(-diffs).verdict() == "loses to"
    level = effect(np.array([0.6, -0.5, 0.4, -0.6, 0.2, -0.1] * 2))
    assert level.verdict() == "shows no detectable difference from" and level.mde > 0.3
    same = effect(np.zeros(12))
    assert (same.mean, same.low, same.high, same.p) == (0.0, 0.0, 0.0, 1.0)


def test_compare_pairs_by_seed_across_cells():
    rows = (_rows("a", "normal", 0.0, [1, 2, 3, 4]) + _rows("b", "normal", 0.0, [0, 0, 0, 0])
            + _rows("a", "tall", 0.0, [1, 1, 1], first_seed=10)
            + _rows("b", "tall", 0.0, [2, 3, 4], first_seed=11))  # shares seeds 11, 12
    c = compare(rows, "a", "b", resamples=200)
    assert c.cells[("normal", 0.0)].mean == 2.5
    assert c.cells[("tall", 0.0)].n == 2 and c.cells[("tall", 0.0)].mean == -1.5
    assert c.across.mean == pytest.approx(0.5) and c.across.n == 2
    assert c.pooled.n == 6
    assert compare(rows, "a", "c") is None
    assert set(compare(rows, "a", "b", cells=[("tall", 0.0)]).cells) == {("tall", 0.0)}


def test_the_validation_cells_choose_the_variant():
    rows = []
    for split, height, gain in (("validation", 0.0, 0.5), ("test", 0.01, -0.5)):
        rows += [r | {"split": split} for r in _rows("retrieval", "normal", height, [0] * 4)]
        rows += [r | {"split": split} for r in _rows("v1", "normal", height, [gain] * 4)]
        rows += [r | {"split": split} for r in _rows("v2", "normal", height, [-gain] * 4)]
    pick, scores = choose_variant(rows, ("v2", "v1"))
    assert pick == "v1" and scores == {"v1": 0.5, "v2": -0.5}


def _ceiling_rows(table: np.ndarray) -> list[dict]:
    return [{"robot": "normal", "height": 0.0, "candidate": g, "phase": "fresh",
             "seed": s, "reward": float(table[g, s])}
            for g, s in itertools.product(range(table.shape[0]), range(table.shape[1]))]


def test_the_ceiling_cross_fitted_is_honest_where_the_in_sample_one_is_not():
    rng = np.random.default_rng(1)
    cross, in_sample = np.mean([  # 25 equally good gaits, no real headroom, 10 contexts
        crossfit_ceiling(_ceiling_rows(rng.normal(0.0, 0.3, (25, 12))),
                         {("normal", 0.0): 0})[("normal", 0.0)] for _ in range(10)], axis=0)
    assert in_sample > 0.08 and abs(cross) < 0.06  # picking the best of 25 on its own seeds
    noise = rng.normal(0.0, 0.3, (25, 12))
    better = noise.copy()
    better[7] += 0.5  # one gait truly better than retrieval's (0)
    cross, _ = crossfit_ceiling(_ceiling_rows(better), {("normal", 0.0): 0})[("normal", 0.0)]
    assert cross > 0.3


def test_fill_replaces_only_marked_blocks():
    text = "a\n<!-- claims:x -->\nold\n<!-- /claims:x -->\nb\n"
    assert fill(text, {"x": ["new", "lines"]}) == (
        "a\n<!-- claims:x -->\nnew\nlines\n<!-- /claims:x -->\nb\n")
    assert marked(text) == {"x": "old\n"}
    with pytest.raises(KeyError, match="'x'"):
        fill(text, {})


@pytest.fixture(scope="module")
def committed():
    return claims(REPO / "results")


def test_every_claim_of_the_readme_docs_and_reports_is_the_committed_runs(committed):
    # The README's and docs/results.md's claims, and each study report's effects, are
    # generated from results/ (python scripts/results_tables.py --write); they must still be
    # what the rollouts say.
    documents = [*(REPO / d for d in DOCUMENTS),
                 *sorted((REPO / "results").glob("**/report.md"))]
    seen = set()
    for path in documents:
        for name, body in marked(path.read_text()).items():
            folder = path.parent.relative_to(REPO / "results").as_posix() \
                if path.is_relative_to(REPO / "results") else None
            key = f"effects:{folder}" if name == "effects" else name
            assert body == "\n".join(committed[key]) + "\n", (path, name)
            seen.add(key)
    assert {"summary", "ceiling"} | {k for k in committed if k.startswith("effects:")} <= seen


def test_the_normal_robots_model_loses_to_random_and_the_readme_says_so(committed):
    text = "\n".join(committed["summary"])
    assert "**normal robot, the model against random**" in text
    normal = next(line for line in committed["summary"]
                  if line.startswith("- **normal robot, the model against random**"))
    assert "fresh rollouts the model loses to random, -0.107" in normal
    assert "method p = 0.006" in normal  # the ANOVA beside its direction, never alone
    # no typed sentence says it either: only the generated blocks (checked against the
    # rollouts above) may say "beats", of whichever method the data say it of
    typed = MARKER.sub("", (REPO / "README.md").read_text())
    assert "beats random" not in typed


def test_every_held_out_kind_states_its_mde(committed):
    found = studies(REPO / "results")
    assert len(found) >= 10
    for s in found:
        for c in s.comparisons:
            assert all(e.mde > 0 for e in c.cells.values())
            assert c.across.mde > 0
    ceiling = "\n".join(committed["ceiling"])
    assert "| validation (10) |" in ceiling and "| test (9) |" in ceiling
    assert "cross-fitted" in ceiling


@pytest.mark.slow
def test_an_inconsistent_ga_is_refused_at_load_naming_both_keys(tmp_path):
    # the library's GA resamples its 5 fittest; a population of 4 cannot
    out = run("reproduce.py", "stages=[paper]", "experiment=quick", "~experiment.ga.reevaluate",
              f"hydra.run.dir={tmp_path}/run", f"cache={tmp_path / 'cache.json'}", *FAST)
    assert out.returncode == 2, out.stderr[-1000:]
    error = out.stderr.strip().splitlines()
    assert len(error) == 1 and "Traceback" not in out.stderr
    assert "experiment.ga.population=4" in error[0] and "reevaluate=5" in error[0]


@pytest.mark.slow
def test_the_documented_smoke_run_runs_every_stage_from_a_fresh_checkout(tmp_path):
    # `dcgait reproduce experiment=quick`, as the README documents it, in a copy of the
    # tracked files only (no cache, no trained-on-first-use model), with short rollouts
    clone = tmp_path / "clone"
    tracked = subprocess.run(["git", "ls-files", "-z"], cwd=REPO, capture_output=True,
                             check=True).stdout.decode().split("\0")
    for name in filter(None, tracked):
        if (REPO / name).is_file():
            (clone / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(REPO / name, clone / name)
    out = tmp_path / "run"
    done = subprocess.run(
        [sys.executable, "-m", "dcgait", "reproduce", "experiment=quick",
         f"hydra.run.dir={out}", *FAST], cwd=clone, capture_output=True, text=True,
        timeout=900, env={**os.environ, "PYTHONPATH": str(clone)})
    assert done.returncode == 0, done.stderr[-3000:]
    report = (out / "report.md").read_text()
    for stage in ("## Figs. 5-6", "## Heights the library lacks",
                  "## What choosing among the library's own gaits can reach",
                  "## Beyond the paper"):
        assert stage in report, stage
    assert "effects, CIs and minimum detectable effects" in report
    heights = (out / "missing_heights" / "report.md").read_text()
    assert "| 0.025 |" in heights and "Sample efficiency" not in heights
    assert "## heights the library lacks: effects, CIs and minimum detectable" in heights
    assert not (out / "missing_heights" / "efficiency.csv").exists()
    ceiling = (out / "library_ceiling" / "report.md").read_text()
    assert "### The headroom, cross-fitted" in ceiling and "<!-- claims:ceiling -->" in ceiling
    assert (out / "beyond_rollouts.csv").stat().st_size > 0


def test_section_quotes_one_markdown_section(tmp_path):
    from dcgait.studies.claims import section

    path = tmp_path / "report.md"
    path.write_text("# R\n\n## A\n\nx\n### A.1\n\ny\n## B\n\nz\n")
    assert section(path, "## A") == ["", "x", "### A.1", "", "y", ""]
    assert section(path, "### A.1") == ["", "y", ""]
    assert section(path, "## B") == ["", "z", ""]
    assert section(path, "## C") == []


def test_a_job_run_is_set_against_the_study_reference_of_the_same_robot():
    """A damaged preset against the damage study's intact reference; an unseen robot against
    the GA from scratch on the transfer study's robot of the same lengths and height; a robot
    neither study holds against nothing."""
    import json

    from dcgait.robot import Morphology

    root = REPO / "results"
    damage = json.loads((root / "adapt" / "checkpoint.json").read_text())["references"]
    transfer = json.loads((root / "adapt_transfer" / "checkpoint.json").read_text())
    flat = {"obstacle_height": 0.0}
    normal = Morphology.preset("normal")
    hurt = {"robot": normal.with_faults(["LM:missing"]).to_dict(), "terrain": flat}
    assert job_reference(hurt, root) == (damage["normal"]["fresh_median"], "intact reference")
    lengths = {"coxa": [0.0765] * 6, "femur": [0.0218] * 6, "tibia": [0.1486] * 6}
    u04 = {"robot": {"name": "mine", **lengths}, "terrain": flat}
    assert job_reference(u04, root) == (
        transfer["references"]["u04_h0.000"]["fresh_median"], "GA from scratch on u04")
    assert job_reference({**u04, "terrain": {"obstacle_height": 0.01}}, root) == (None, "")
    other = {"robot": {**u04["robot"], "tibia": [0.15] * 6}, "terrain": flat}
    assert job_reference(other, root) == (None, "")
    assert job_reference({"robot": normal.to_dict(), "terrain": flat}, root) == (None, "")
