"""Does the default ``infer`` answer at least as well as re-using the library? Measured.

    python scripts/infer_study.py                               # 5 presets x {0, 0.02, 0.05} m
    python scripts/infer_study.py 'presets=[normal]' 'obstacle_heights=[0.0]' fresh_rollouts=8
    python scripts/infer_study.py report_only=true              # report.md again, no rollouts

In every cell (a preset robot and an obstacle height) the default ``infer``
(:mod:`dcgait.inference`: the model's beams and the library's nearest gaits, screened by the
job's 64 rollouts) chooses a gait, ``runs`` times independently (the job's choice depends on
its rollouts' seeds: run ``r`` uses ``search.seed + RUN_STRIDE r``); its rival is the nearest
library gait (retrieval's first, no rollouts). Each run's choice and that gait are judged on
``fresh_rollouts`` rollouts on the same fresh seeds, which no choice saw
(``SeedPlan(seed).fresh`` of the run). The effect of a cell is the mean over runs and seeds of
the paired difference (chosen - nearest library gait) with a bootstrap 95 % CI over them;
across cells, the mean of the cells' effects with a bootstrap 95 % CI over cells
(scipy.stats.bootstrap, percentile) and a Wilcoxon signed-rank test across cells (scipy).

Writes into ``out`` (default ``results/infer/``): ``rollouts.csv`` (every fresh rollout),
``cells.csv`` (per cell: the chosen gait's source, the job's and the fresh medians, the effect
and its CI; and the across-cells row), ``runs.csv`` (with more than one run: each run's
choice), ``report.md`` and ``provenance.json``.
"""

from __future__ import annotations

import csv
import json
import logging
import statistics
from collections import Counter
from dataclasses import replace
from pathlib import Path

import hydra
import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf
from scipy.stats import bootstrap, wilcoxon

from dcgait._io import atomic_write_csv as write_csv
from dcgait._io import atomic_write_text
from dcgait.inference import ProposalPlan, judge, propose
from dcgait.jobs._cli import evaluator, exit_on_user_error, sim_config, terrain
from dcgait.library import BehaviorLibrary
from dcgait.provenance import file_sha256, provenance
from dcgait.registry import DEFAULT_MODEL, DEFAULT_MODES, load_model
from dcgait.robot import Morphology
from dcgait.seeds import SeedPlan
from dcgait.verify import median_reward

log = logging.getLogger("dcgait.infer_study")

#: Job run ``r`` of a cell draws its seeds from ``SeedPlan(search.seed + RUN_STRIDE r)``: the
#: plan's seeds span less than this, so no two runs share one.
RUN_STRIDE = 1000


def mean_with_ci(values, resamples: int, seed: int) -> tuple[float, float, float]:
    """``(mean, low, high)``: the mean and its percentile-bootstrap 95 % CI (the mean itself
    at both ends when the values do not vary)."""
    values = np.asarray(values, dtype=float)
    mean = float(values.mean())
    if values.size < 2 or np.ptp(values) == 0:
        return mean, mean, mean
    ci = bootstrap((values,), np.mean, confidence_level=0.95, n_resamples=resamples,
                   method="percentile", random_state=seed).confidence_interval
    return mean, float(ci.low), float(ci.high)


def study_cell(cfg: DictConfig, plan: ProposalPlan, model, library, ev,
               robot: Morphology, height: float) -> tuple[dict, list[dict], list[dict]]:
    """One cell: ``cfg.runs`` independent jobs (run ``r`` on the seeds of ``search.seed +
    RUN_STRIDE r``), each job's choice and the nearest library gait judged on that job's
    fresh seeds.

    Returns:
        the cell's summary row, one row per job run and the fresh rollout rows.
    """
    world = terrain(cfg, obstacle_height=height)
    proposals = propose(model, library, robot, height, cfg.behavior, plan)
    nearest = next(i for i, p in enumerate(proposals) if p.source == "library")
    runs, rows, ours, theirs = [], [], [], []
    for run in range(cfg.runs):
        job = replace(plan, seed=plan.seed + RUN_STRIDE * run)
        results, chosen = judge(proposals, robot, world, ev, job)
        fresh = SeedPlan(job.seed).fresh(cfg.fresh_rollouts)
        n = len(fresh)
        judged = ev.evaluate(robot, world, torch.stack([proposals[chosen].params,
                                                        proposals[nearest].params]
                                                       ).repeat_interleave(n, dim=0), fresh * 2)
        rows += [{"robot": robot.name, "height": height, "run": run, "method": method,
                  "candidate": proposals[index].label, "seed": r.seed, "reward": r.reward,
                  "x_dist": r.x_dist, "y_dist": r.y_dist, "fell": r.fell}
                 for method, index, rs in (("infer", chosen, judged[:n]),
                                           ("nearest_library", nearest, judged[n:]))
                 for r in rs]
        ours += judged[:n]
        theirs += judged[n:]
        runs.append({"robot": robot.name, "height": height, "run": run, "seed": job.seed,
                     "chosen": proposals[chosen].label,
                     "chosen_source": proposals[chosen].source,
                     "job_median_reward": median_reward(results[chosen]),
                     "job_rollouts": len(results[chosen]),
                     "fresh_median_reward": median_reward(judged[:n]),
                     "nearest_fresh_median_reward": median_reward(judged[n:])})
    effect, low, high = mean_with_ci([a.reward - b.reward for a, b in zip(ours, theirs)],
                                     cfg.bootstrap_resamples, cfg.bootstrap_seed)
    chosen = Counter(r["chosen"] for r in runs)
    cell = {"robot": robot.name, "height": height,
            "chosen": next(iter(chosen)) if len(chosen) == 1 else
            "; ".join(f"{label} x{k}" for label, k in chosen.most_common()),
            "chosen_source": Counter(r["chosen_source"] for r in runs).most_common(1)[0][0],
            "job_median_reward": statistics.mean(r["job_median_reward"] for r in runs),
            "job_rollouts": runs[0]["job_rollouts"],
            "nearest_library": proposals[nearest].label,
            "fresh_median_reward": median_reward(ours),
            "fresh_median_forward_m": statistics.median(r.y_dist for r in ours),
            "nearest_fresh_median_reward": median_reward(theirs),
            "nearest_fresh_median_forward_m": statistics.median(r.y_dist for r in theirs),
            "effect": effect, "effect_low": low, "effect_high": high, "seeds": len(ours)}
    return cell, runs, rows


def mde(sd: float, n: int) -> float:
    """The smallest true mean effect a two-sided one-sample t-test at alpha 0.05 detects with
    80 % power, for ``n`` observations of standard deviation ``sd`` (statsmodels)."""
    from statsmodels.stats.power import TTestPower

    if n < 2 or not sd > 0:
        return float("inf")
    return sd * float(TTestPower().solve_power(nobs=n, alpha=0.05, power=0.8))


def report(cfg: DictConfig, plan: ProposalPlan, cells: list[dict], runs: list[dict],
           across: dict, record: dict) -> str:
    """The markdown report; every number and verdict from the run's data."""
    margin = cfg.non_inferiority_margin
    verdict = ("non-inferior" if across["effect_low"] > -margin else
               "not shown non-inferior") + f" (margin {margin})"
    lines = ["# Does `infer` answer at least as well as the library?", "",
             f"Code git {record['git_revision']}; model {Path(record['model']).name} (git "
             f"{record['model_git_revision']}); library {Path(record['library']).name} (sha256 "
             f"{record['library_sha256'][:12]}); {record['date']}. Generated by "
             f"`scripts/infer_study.py`; nothing is typed by hand.", "",
             f"The job: {plan.describe()} (seed {plan.seed}). " + (
                 f"Each cell runs {cfg.runs} independent jobs (run r on the seeds of "
                 f"{plan.seed} + {RUN_STRIDE} r, `runs.csv` has each one's choice); each "
                 f"job's chosen gait and the nearest library gait (retrieval's first) are "
                 f"judged on the same {cfg.fresh_rollouts} fresh rollouts of that job (seeds "
                 f"it never used). Effect: the mean over runs and seeds of the paired "
                 f"difference in reward (chosen − nearest), with a bootstrap 95 % CI over "
                 f"them; the fresh medians pool the runs' fresh rollouts, the job median is "
                 f"the mean of the runs' own. "
                 if cfg.runs > 1 else
                 f"Each cell's chosen gait and the nearest library gait (retrieval's first) "
                 f"are judged on the same {cfg.fresh_rollouts} fresh rollouts (seeds the job "
                 f"never used). Effect: the mean over seeds of the paired difference in reward "
                 f"(chosen − nearest), with a bootstrap 95 % CI over seeds. ")
             + f"Forward: median y distance in m over the scored {record['scored_s']:.1f} s.",
             "",
             "| robot | obstacle (m) | chosen | job median (reward) | fresh median (reward) | "
             "fresh forward (m) | nearest library gait | its fresh median (reward) | its "
             "forward (m) | effect [95 % CI] (reward) |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for c in cells:
        lines.append(
            f"| {c['robot']} | {c['height']:.2f} | {c['chosen']} | "
            f"{c['job_median_reward']:.3f} ({c['job_rollouts']}) | "
            f"{c['fresh_median_reward']:.3f} | {c['fresh_median_forward_m']:.3f} | "
            f"{c['nearest_library'].removeprefix('library gait ')} | "
            f"{c['nearest_fresh_median_reward']:.3f} | "
            f"{c['nearest_fresh_median_forward_m']:.3f} | {c['effect']:+.3f} "
            f"[{c['effect_low']:+.3f}, {c['effect_high']:+.3f}] |")
    chosen = runs if cfg.runs > 1 else cells
    sources = {s: sum(c["chosen_source"] == s for c in chosen) for s in ("beam", "library",
                                                                         "draw")}
    unit = f" of the {len(runs)} job runs" if cfg.runs > 1 else " cells"
    flat = [c for c in cells if c["robot"] == "normal" and c["height"] == 0.0]
    per = f" of {cfg.runs} job runs per cell" if cfg.runs > 1 else ""
    lines += ["", f"**Across the {len(cells)} cells**: mean effect {across['effect']:+.3f} "
              f"[{across['effect_low']:+.3f}, {across['effect_high']:+.3f}]{per} (bootstrap "
              f"95 % CI over cells), Wilcoxon signed-rank p = {across['p']:.3g}, MDE "
              f"{across['mde']:.3f} (80 % power); {across['higher']} "
              f"cells above 0, {across['lower']} below: {verdict}.",
              f"The chosen gait came from a model beam in {sources['beam']}{unit}, from the "
              f"library in {sources['library']}"
              + (f", from a draw in {sources['draw']}" if sources["draw"] else "") + "."]
    if flat:
        chose = (f"over {cfg.runs} job runs `infer` chose {flat[0]['chosen']}, whose fresh "
                 f"rollouts walk a median" if cfg.runs > 1 else
                 f"`infer` chooses {flat[0]['chosen']}, whose fresh median walks")
        lines.append(f"The Quickstart (normal robot, flat ground): {chose} "
                     f"{flat[0]['fresh_median_forward_m']:.2f} m forward (median reward "
                     f"{flat[0]['fresh_median_reward']:.3f}, {flat[0]['seeds']} rollouts).")
    return "\n".join(lines) + "\n"


def _read_csv(path: Path) -> list[dict]:
    """A CSV this script wrote, numbers as numbers."""
    def value(text: str):
        for kind in (int, float):
            try:
                return kind(text)
            except ValueError:
                pass
        return text

    with path.open(newline="") as f:
        return [{k: value(v) for k, v in row.items()} for row in csv.DictReader(f)]


def rewrite_report(out: Path) -> str:
    """``report.md`` again from ``out``'s CSVs and ``provenance.json``, with the run's own
    configuration; no rollouts."""
    paths = [out / name for name in ("provenance.json", "cells.csv")]
    missing = [p for p in paths if not p.is_file()]
    if missing:
        raise FileNotFoundError(f"report_only: no {missing[0]}; run the study into out first")
    record = json.loads(paths[0].read_text())
    cfg = OmegaConf.merge({"runs": 1}, record["config"])
    plan = ProposalPlan.from_mapping(OmegaConf.to_container(cfg.search, resolve=True))
    *cells, across = _read_csv(paths[1])
    runs = _read_csv(out / "runs.csv") if (out / "runs.csv").is_file() else []
    text = report(cfg, plan, cells, runs, across, record)
    atomic_write_text(out / "report.md", text)
    return text


@hydra.main(config_path="../dcgait/conf", config_name="infer_study", version_base=None)
@exit_on_user_error
def main(cfg: DictConfig) -> None:
    if cfg.report_only:
        rewrite_report(Path(cfg.out))
        log.info(f"rewrote {cfg.out}/report.md")
        return
    plan = ProposalPlan.from_mapping(OmegaConf.to_container(cfg.search, resolve=True))
    if not plan.retrieved:
        raise ValueError("search.retrieved=0: the study needs the nearest library gait")
    if not (isinstance(cfg.fresh_rollouts, int) and 2 <= cfg.fresh_rollouts <= 500):
        raise ValueError(f"fresh_rollouts={cfg.fresh_rollouts!r}: need an integer in 2..500")
    if not (isinstance(cfg.runs, int) and not isinstance(cfg.runs, bool) and cfg.runs >= 1):
        raise ValueError(f"runs={cfg.runs!r}: need an integer >= 1 (job runs per cell)")
    robots = [Morphology.preset(name) for name in cfg.presets]
    checkpoint = cfg.checkpoint or (DEFAULT_MODES if cfg.model.kind == "modes"
                                    else DEFAULT_MODEL)
    model, model_provenance = load_model(checkpoint)
    library = BehaviorLibrary.load(cfg.library.path)
    library_sha256 = file_sha256(cfg.library.path)  # as read: another job may rewrite it
    sim = sim_config(cfg)
    record = provenance(OmegaConf.to_container(cfg, resolve=True), plan.seed,
                        model=str(checkpoint),
                        model_git_revision=model_provenance.get("git_revision"),
                        library=str(cfg.library.path), library_sha256=library_sha256,
                        scored_s=sim.duration - sim.startup)  # the code as the run starts
    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    cells, runs, rows = [], [], []
    with evaluator(cfg, sim) as ev:
        for robot in robots:
            for height in cfg.obstacle_heights:
                cell, cell_runs, cell_rows = study_cell(cfg, plan, model, library, ev,
                                                        robot, float(height))
                cells.append(cell)
                runs += cell_runs
                rows += cell_rows
                log.info(f"{robot.name} {height:.2f} m: chose {cell['chosen']}, fresh median "
                         f"{cell['fresh_median_reward']:.3f} ({cell['fresh_median_forward_m']:.2f}"
                         f" m) against {cell['nearest_library']} "
                         f"{cell['nearest_fresh_median_reward']:.3f}; effect "
                         f"{cell['effect']:+.3f}")
    effects = [c["effect"] for c in cells]
    mean, low, high = mean_with_ci(effects, cfg.bootstrap_resamples, cfg.bootstrap_seed)
    p = 1.0 if not any(effects) else float(wilcoxon(effects).pvalue)
    across = {"robot": "across cells", "effect": mean, "effect_low": low, "effect_high": high,
              "p": p, "mde": mde(float(np.std(effects, ddof=1)), len(effects)),
              "higher": sum(e > 0 for e in effects),
              "lower": sum(e < 0 for e in effects), "cells": len(cells)}
    write_csv(out / "rollouts.csv", rows)
    write_csv(out / "cells.csv", [*cells, across])
    if cfg.runs > 1:
        write_csv(out / "runs.csv", runs)
    atomic_write_text(out / "provenance.json", json.dumps(record, indent=1) + "\n")
    text = report(cfg, plan, cells, runs, across, record)
    atomic_write_text(out / "report.md", text)
    log.info(f"across {len(cells)} cells: mean effect {mean:+.3f} [{low:+.3f}, {high:+.3f}], "
             f"Wilcoxon p = {p:.3g}; wrote {out}")


if __name__ == "__main__":
    main()
