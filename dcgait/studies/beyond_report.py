"""The beyond study's report text (markdown lines), generated from its rows and tests."""

from __future__ import annotations

import numpy as np

from ..seeds import SeedPlan
from .beyond import (
    ADAPT_METHODS,
    ADAPT_REFERENCES,
    DAMAGED_METHODS,
    EFFICIENCY_METHODS,
    LABELS,
    PROPOSERS,
    RIVALS,
    UNSEEN_METHODS,
    BeyondConfig,
)
from .stats import median_of, resolution


def report(config: BeyondConfig, rows: list[dict], summary: list[dict],
           efficiency_rows: list[dict], tested: list[dict]) -> list[str]:
    """The report's section on unseen and damaged robots (markdown lines); ``summary`` is
    :func:`dcgait.studies.stats.summarize` of the fresh rollouts, ``tested``
    :func:`comparisons`."""
    plan = SeedPlan(config.seed)
    lines = ["## Beyond the paper: unseen robots and failed joints", "",
             f"Each method chooses its gait on the protocol of Figs. 5-6 ({config.width} "
             f"candidates x {_rollouts(config.rollouts)}, seeds from {config.seed}); every "
             f"figure is that gait's {_rollouts(config.fresh_rollouts)} on seeds no choice "
             f"saw (from {plan.fresh(1)[0]}): median (95 % bootstrap CI). Paired tests: "
             "Wilcoxon signed-rank by seed on those rollouts, Holm-corrected across the cells "
             "of each case and comparison; a win or a loss counts only at Holm p < 0.05.", ""]
    for case, title in (("unseen", "Unseen robots and heights"),
                        ("damaged", "Robots with a failed joint")):
        robots = list(dict.fromkeys(r["robot"] for r in rows if r["case"] == case))
        if not robots:
            continue
        base = UNSEEN_METHODS if case == "unseen" else DAMAGED_METHODS
        mine = [t for t in tested if t["case"] == case]
        lines += [f"### {title}", ""]
        lines += _table(rows, summary, robots, base)
        lines += [_optimism(rows, case, base), ""]
        lines += _tests_table([t for t in mine if not PROPOSERS[t["method"]].screened])
        lines += _by_cell(mine, "gm_expanded", RIVALS[case])
        if config.screen:
            a = config.screen
            budget = a["proposals"] * a["screen_rollouts"] + a["keep"] * config.rollouts
            lines += [f"#### {title}: the budget on screened proposals", "",
                      f"{a['proposals']} proposals per method (a model's {config.width} "
                      "beams, then draws from its per-parameter distributions; uniform draws "
                      f"for random), each on {_rollouts(a['screen_rollouts'])} (seeds from "
                      f"{plan.screen(1)[0]}); the {a['keep']} best also on the "
                      f"{_rollouts(config.rollouts)} of the protocol, the best median over all "
                      f"of its rollouts kept: {budget} rollouts per method (the protocol: "
                      f"{config.width * config.rollouts}). Fresh rollouts as above.", ""]
            lines += _table(rows, summary, robots, ADAPT_REFERENCES[case] + ADAPT_METHODS[case])
            lines += _tests_table([t for t in mine if PROPOSERS[t["method"]].screened])
    if tested:
        cells = max(sum(1 for t in tested if (t["case"], t["method"], t["baseline"]) == key)
                    for key in {(t["case"], t["method"], t["baseline"]) for t in tested})
        lines += [resolution(config.fresh_rollouts, cells), ""]
    lines += ["### Sample efficiency", "",
              f"Rollouts ({config.efficiency_rollouts} per candidate, up to "
              f"{config.efficiency_budget} candidates) until the best median on the choosing "
              "rollouts reached the target: 90 % of the GA's fresh reward on unseen robots, the "
              "intact robot's gait's on damaged ones; in brackets the final incumbent's median "
              "on the fresh seeds.", "",
              "| case | robot | height | target | " + " | ".join(
                  LABELS[m] for m in EFFICIENCY_METHODS) + " |",
              "|---" * (4 + len(EFFICIENCY_METHODS)) + "|"]
    by_cell: dict[tuple, dict] = {}
    for r in efficiency_rows:
        by_cell.setdefault((r["case"], r["robot"], r["height"], r["target"]), {})[
            r["method"]] = r
    for (case, robot, height, target), cell in by_cell.items():
        lines.append(f"| {case} | {robot} | {height:.3f} | {target:.3f} | " + " | ".join(
            _reached(cell[m]) for m in EFFICIENCY_METHODS) + " |")
    lines.append("")
    return lines


def _table(rows: list[dict], summary: list[dict], robots: list[str], methods: tuple,
           ) -> list[str]:
    """A markdown table of median [CI] per robot, height and method."""
    lines = ["| robot | height (m) | " + " | ".join(LABELS[m] for m in methods) + " |",
             "|---" * (len(methods) + 2) + "|"]
    for robot in robots:
        for height in sorted({r["height"] for r in rows if r["robot"] == robot}):
            cells = {s["method"]: s for s in summary if s["robot"] == robot
                     and s["height"] == height}
            lines.append(f"| {robot} | {height:.3f} | " + " | ".join(
                f"{cells[m]['median']:.3f} [{cells[m]['ci_low']:.3f}, "
                f"{cells[m]['ci_high']:.3f}]" for m in methods) + " |")
    return lines + [""]


def _optimism(rows: list[dict], case: str, methods: tuple) -> str:
    """How much choosing on the judging rollouts would have flattered each method."""
    cells = sorted({(r["robot"], r["height"]) for r in rows if r["case"] == case})
    gaps = []
    for m in methods:
        gap = np.mean([median_of(rows, "protocol", robot=robot, height=h, method=m)
                       - median_of(rows, "fresh", robot=robot, height=h, method=m)
                       for robot, h in cells])
        gaps.append(f"{LABELS[m]} {gap:+.3f}")
    return ("Mean (protocol median - fresh median) of the kept gait, what judging on the "
            "choosing rollouts would have added: " + "; ".join(gaps) + ".")


def _tests_table(tested: list[dict]) -> list[str]:
    """Per (model, rival): cells, significant wins and losses, cells with a positive effect
    (mean paired difference) and the mean effect."""
    if not tested:
        return []
    lines = ["| model | rival | cells | significant wins | significant losses | higher effect "
             "| mean effect |", "|---|---|---|---|---|---|---|"]
    for method, rival in dict.fromkeys((t["method"], t["baseline"]) for t in tested):
        cells = [t for t in tested if (t["method"], t["baseline"]) == (method, rival)]
        lines.append(f"| {LABELS[method]} | {LABELS[rival]} | {len(cells)} | "
                     f"{sum(t['win'] for t in cells)} | {sum(t['loss'] for t in cells)} | "
                     f"{sum(t['effect'] > 0 for t in cells)} | "
                     f"{np.mean([t['effect'] for t in cells]):+.3f} |")
    return lines + [""]


def _by_cell(tested: list[dict], method: str, rivals: tuple) -> list[str]:
    """Cell by cell, ``method``'s effect (mean paired difference) against each rival (Holm
    p)."""
    mine = {(t["robot"], t["height"], t["baseline"]): t for t in tested
            if t["method"] == method}
    rivals = tuple(r for r in rivals if any(k[2] == r for k in mine))
    if not rivals:
        return []
    lines = [f"{LABELS[method]}, cell by cell: the effect (mean paired difference) on the fresh "
             "rollouts "
             "(Holm p).", "",
             "| robot | height (m) | " + " | ".join(f"vs {LABELS[r]}" for r in rivals) + " |",
             "|---" * (len(rivals) + 2) + "|"]
    for robot, height in sorted({(k[0], k[1]) for k in mine}, key=lambda c: c):
        lines.append(f"| {robot} | {height:.3f} | " + " | ".join(
            f"{mine[(robot, height, r)]['effect']:+.3f} "
            f"({mine[(robot, height, r)]['holm_p']:.3g})" if (robot, height, r) in mine
            else "–" for r in rivals) + " |")
    return lines + [""]


def _rollouts(n: int) -> str:
    return f"{n} rollout" + ("s" if n != 1 else "")


def _reached(row: dict) -> str:
    need = row["rollouts_to_target"]
    return (f"{need}" if need is not None else "not reached") + \
        f" (best {row['best']:.3f}, fresh {row['fresh_best']:.3f})"
