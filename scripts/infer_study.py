"""Does the default ``infer`` answer at least as well as re-using the library? Measured.

    python scripts/infer_study.py                               # 5 presets x {0, 0.02, 0.05} m
    python scripts/infer_study.py 'presets=[normal]' 'obstacle_heights=[0.0]' fresh_rollouts=8

In every cell (a preset robot and an obstacle height) the default ``infer``
(:mod:`dcgait.inference`: the model's beams and the library's nearest gaits, screened by the
job's 64 rollouts) chooses a gait; its rival is the nearest library gait (retrieval's first,
no rollouts). Both are judged on ``fresh_rollouts`` rollouts on the same fresh seeds, which no
choice saw (``SeedPlan(search.seed).fresh``). The effect of a cell is the mean over seeds of
the paired difference (chosen - nearest library gait) with a bootstrap 95 % CI over seeds;
across cells, the mean of the cells' effects with a bootstrap 95 % CI over cells
(scipy.stats.bootstrap, percentile) and a Wilcoxon signed-rank test across cells (scipy).

Writes into ``out`` (default ``results/infer/``): ``rollouts.csv`` (every fresh rollout),
``cells.csv`` (per cell: the chosen gait's source, the job's and the fresh medians, the effect
and its CI; and the across-cells row), ``report.md`` and ``provenance.json``.
"""

from __future__ import annotations

import json
import logging
import statistics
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
               robot: Morphology, height: float) -> tuple[dict, list[dict]]:
    """One cell: the job's choice and the nearest library gait, both on the fresh seeds.

    Returns:
        the cell's summary row and its fresh rollout rows.
    """
    world = terrain(cfg, obstacle_height=height)
    proposals = propose(model, library, robot, height, cfg.behavior, plan)
    results, chosen = judge(proposals, robot, world, ev, plan)
    nearest = next(i for i, p in enumerate(proposals) if p.source == "library")
    fresh = SeedPlan(plan.seed).fresh(cfg.fresh_rollouts)
    n = len(fresh)
    judged = ev.evaluate(robot, world, torch.stack([proposals[chosen].params,
                                                    proposals[nearest].params]
                                                   ).repeat_interleave(n, dim=0), fresh * 2)
    ours, theirs = judged[:n], judged[n:]
    rows = [{"robot": robot.name, "height": height, "method": method,
             "candidate": proposals[index].label, "seed": r.seed, "reward": r.reward,
             "x_dist": r.x_dist, "y_dist": r.y_dist, "fell": r.fell}
            for method, index, rs in (("infer", chosen, ours), ("nearest_library", nearest,
                                                                 theirs)) for r in rs]
    effect, low, high = mean_with_ci([a.reward - b.reward for a, b in zip(ours, theirs)],
                                     cfg.bootstrap_resamples, cfg.bootstrap_seed)
    cell = {"robot": robot.name, "height": height, "chosen": proposals[chosen].label,
            "chosen_source": proposals[chosen].source,
            "job_median_reward": median_reward(results[chosen]),
            "job_rollouts": len(results[chosen]),
            "nearest_library": proposals[nearest].label,
            "fresh_median_reward": median_reward(ours),
            "fresh_median_forward_m": statistics.median(r.y_dist for r in ours),
            "nearest_fresh_median_reward": median_reward(theirs),
            "nearest_fresh_median_forward_m": statistics.median(r.y_dist for r in theirs),
            "effect": effect, "effect_low": low, "effect_high": high, "seeds": n}
    return cell, rows


def mde(sd: float, n: int) -> float:
    """The smallest true mean effect a two-sided one-sample t-test at alpha 0.05 detects with
    80 % power, for ``n`` observations of standard deviation ``sd`` (statsmodels)."""
    from statsmodels.stats.power import TTestPower

    if n < 2 or not sd > 0:
        return float("inf")
    return sd * float(TTestPower().solve_power(nobs=n, alpha=0.05, power=0.8))


def report(cfg: DictConfig, plan: ProposalPlan, cells: list[dict], across: dict,
           record: dict) -> str:
    """The markdown report; every number and verdict from the run's data."""
    margin = cfg.non_inferiority_margin
    verdict = ("non-inferior" if across["effect_low"] > -margin else
               "not shown non-inferior") + f" (margin {margin})"
    lines = ["# Does `infer` answer at least as well as the library?", "",
             f"Code git {record['git_revision']}; model {Path(record['model']).name} (git "
             f"{record['model_git_revision']}); library {Path(record['library']).name} (sha256 "
             f"{record['library_sha256'][:12]}); {record['date']}. Generated by "
             f"`scripts/infer_study.py`; nothing is typed by hand.", "",
             f"The job: {plan.describe()} (seed {plan.seed}). Each cell's chosen gait and the "
             f"nearest library gait (retrieval's first) are judged on the same "
             f"{cfg.fresh_rollouts} fresh rollouts (seeds the job never used). Effect: the "
             f"mean over seeds of the paired difference in reward (chosen − nearest), with a "
             f"bootstrap 95 % CI over seeds. Forward: median y distance in m over "
             f"the scored {record['scored_s']:.1f} s.", "",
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
    sources = {s: sum(c["chosen_source"] == s for c in cells) for s in ("beam", "library",
                                                                        "draw")}
    flat = [c for c in cells if c["robot"] == "normal" and c["height"] == 0.0]
    lines += ["", f"**Across the {len(cells)} cells**: mean effect {across['effect']:+.3f} "
              f"[{across['effect_low']:+.3f}, {across['effect_high']:+.3f}] (bootstrap 95 % CI "
              f"over cells), Wilcoxon signed-rank p = {across['p']:.3g}, MDE {across['mde']:.3f} "
              f"(80 % power); {across['higher']} "
              f"cells above 0, {across['lower']} below: {verdict}.",
              f"The chosen gait came from a model beam in {sources['beam']} cells, from the "
              f"library in {sources['library']}"
              + (f", from a draw in {sources['draw']}" if sources["draw"] else "") + "."]
    if flat:
        lines.append(f"The Quickstart (normal robot, flat ground): `infer` chooses "
                     f"{flat[0]['chosen']}, whose fresh median walks "
                     f"{flat[0]['fresh_median_forward_m']:.2f} m forward (median reward "
                     f"{flat[0]['fresh_median_reward']:.3f}, {flat[0]['seeds']} rollouts).")
    return "\n".join(lines) + "\n"


@hydra.main(config_path="../dcgait/conf", config_name="infer_study", version_base=None)
@exit_on_user_error
def main(cfg: DictConfig) -> None:
    plan = ProposalPlan.from_mapping(OmegaConf.to_container(cfg.search, resolve=True))
    if not plan.retrieved:
        raise ValueError("search.retrieved=0: the study needs the nearest library gait")
    if not (isinstance(cfg.fresh_rollouts, int) and cfg.fresh_rollouts >= 2):
        raise ValueError(f"fresh_rollouts={cfg.fresh_rollouts!r}: need an integer >= 2")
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
    cells, rows = [], []
    with evaluator(cfg, sim) as ev:
        for robot in robots:
            for height in cfg.obstacle_heights:
                cell, cell_rows = study_cell(cfg, plan, model, library, ev,
                                             robot, float(height))
                cells.append(cell)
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
    atomic_write_text(out / "provenance.json", json.dumps(record, indent=1) + "\n")
    text = report(cfg, plan, cells, across, record)
    atomic_write_text(out / "report.md", text)
    log.info(f"across {len(cells)} cells: mean effect {mean:+.3f} [{low:+.3f}, {high:+.3f}], "
             f"Wilcoxon p = {p:.3g}; wrote {out}")


if __name__ == "__main__":
    main()
