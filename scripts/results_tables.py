"""The markdown tables docs/results.md and the README quote, generated from a reproduction.

    python scripts/results_tables.py results/paper

Reads ``rollouts.csv``, ``paired_tests.csv``, ``held_out_tests.csv`` and ``generalization.csv``
of a ``dcgait reproduce stages=[paper]`` run and prints: the fresh-rollout medians of every
method per robot and height, and per study the paired tests summarized as "cells with a
higher median / significant wins / significant losses (Holm)".
"""

from __future__ import annotations

import csv
import statistics
import sys
from collections import defaultdict
from pathlib import Path

METHODS = {"ga": "GA", "random": "random", "graphical_model": "**model**",
           "graphical_model_screened": "model, screened", "retrieval": "retrieval",
           "context_free": "context-free", "ga_snapped": "GA on grid"}
RIVALS = ("random", "retrieval", "context_free", "ga")


def read(path: Path) -> list[dict]:
    with path.open() as f:
        return list(csv.DictReader(f))


def medians(rows: list[dict]) -> list[str]:
    kept = defaultdict(list)
    for r in rows:
        if r["phase"] == "fresh":
            kept[(r["robot"], float(r["height"]), r["method"])].append(float(r["reward"]))
    lines = []
    for robot in sorted({k[0] for k in kept}, key=lambda name: name != "normal"):
        methods = [m for m in METHODS if (robot, 0.0, m) in kept or any(
            k[0] == robot and k[2] == m for k in kept)]
        lines += [f"| {robot}: height (m) | " + " | ".join(METHODS[m] for m in methods) + " |",
                  "|---" * (len(methods) + 1) + "|"]
        for height in sorted({k[1] for k in kept if k[0] == robot}):
            lines.append(f"| {height:.3f} | " + " | ".join(
                f"{statistics.median(kept[(robot, height, m)]):.3f}" for m in methods) + " |")
        lines.append("")
    return lines


def tests_summary(study: str, tests: list[dict], split: str | None = None) -> list[str]:
    lines = []
    for method in dict.fromkeys(t["method"] for t in tests):
        cells = []
        for rival in (*RIVALS, "retrieval_first", "context_free_first"):
            mine = [t for t in tests if t["method"] == method and t["baseline"] == rival
                    and (split is None or t.get("split") == split)]
            if mine:
                higher = sum(float(t["median_difference"]) > 0 for t in mine)
                wins = sum(t["win"] == "True" for t in mine)
                losses = sum(t["loss"] == "True" for t in mine)
                cells.append(f"{rival}: {higher} / {wins} / {losses} of {len(mine)}")
        if cells:
            lines.append(f"| {study} | {method} | " + "; ".join(cells) + " |")
    return lines


def main() -> None:
    run = Path(sys.argv[1] if len(sys.argv) > 1 else "results/paper")
    print("\n".join(medians(read(run / "rollouts.csv"))))
    print("| study | model | rival: higher median / significant wins / significant losses |")
    print("|---|---|---|")
    lines = tests_summary("Figs. 5-6", read(run / "paired_tests.csv"))
    if (run / "held_out_tests.csv").is_file():
        held = read(run / "held_out_tests.csv")
        for split in ("validation", "test"):
            lines += tests_summary(f"leave one context out, {split}", held, split)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
