"""The markdown tables docs/results.md and the README quote, generated from a reproduction.

    python scripts/results_tables.py results/paper results/beyond \
        --held-out results/held_out_gaits --heights results/missing_heights \
        --ceiling results/library_ceiling

Reads ``rollouts.csv``, ``paired_tests.csv``, ``held_out_tests.csv`` and ``generalization.csv``
of a ``dcgait reproduce stages=[paper]`` run (and ``beyond_tests.csv`` of a ``stages=[beyond]``
run, when given) and prints: the fresh-rollout medians of every method per robot and height,
per study the paired tests summarized as "cells with a higher median / significant wins /
significant losses (Holm)", the beyond run's tests of each model against each of its rivals,
and the README's one-table summary (the variant the validation contexts chose, judged on the
test contexts). ``--held-out`` takes the leave-one-context-out tests from another run (one
with more model variants), ``--heights`` adds the Figs. 5-6 tests of a run at heights the
library lacks, ``--ceiling`` the transfer ranker's tests of a ``stages=[ceiling]`` run (its
own table and its rows in the summary).
"""

from __future__ import annotations

import argparse
import csv
import statistics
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
            n = sum(t["method"] == method and t["baseline"] == rival
                    and (split is None or t.get("split") == split) for t in tests)
            if n:
                cells.append(f"{rival}: {cell(tests, method, rival, split)} of {n}")
        if cells:
            lines.append(f"| {study} | {method} | " + "; ".join(cells) + " |")
    return lines


def cell(tests: list[dict], method: str, rival: str, split: str | None = None) -> str:
    """"higher / wins / losses" of ``method`` against ``rival`` ("–" without such tests)."""
    mine = [t for t in tests if t["method"] == method and t["baseline"] == rival
            and (split is None or t.get("split") == split)]
    if not mine:
        return "–"
    return (f"{sum(float(t['median_difference']) > 0 for t in mine)} / "
            f"{sum(t['win'] == 'True' for t in mine)} / {sum(t['loss'] == 'True' for t in mine)}")


def chosen(tests: list[dict], variants: tuple[str, ...], retrieval: str) -> str:
    """The variant with the best mean paired median difference against retrieval on the
    validation contexts (as the report chooses)."""
    def score(variant):
        diffs = [float(t["median_difference"]) for t in tests if t["method"] == variant
                 and t["baseline"] == retrieval and t.get("split") == "validation"]
        return statistics.mean(diffs) if diffs else float("-inf")
    return max(variants, key=score)


def same_gait(rows: list[dict], method: str, rival: str) -> tuple[int, int]:
    """In how many held-out contexts ``method``'s kept gait scored exactly what ``rival``'s did
    on every fresh seed (the same gait: rollouts are deterministic), of how many."""
    fresh = defaultdict(lambda: defaultdict(dict))
    for r in rows:
        if r["phase"] == "fresh" and r["method"] in (method, rival):
            fresh[(r["robot"], r["height"])][r["method"]][r["seed"]] = r["reward"]
    both = [cell for cell in fresh.values() if method in cell and rival in cell]
    return sum(cell[method] == cell[rival] for cell in both), len(both)


def beyond_summary(tests: list[dict]) -> list[str]:
    """Per case and model of a beyond run, every rival it was tested against: higher median /
    significant wins / significant losses."""
    lines = ["| case | model | rival: higher median / significant wins / significant losses |",
             "|---|---|---|"]
    for case, method in dict.fromkeys((t["case"], t["method"]) for t in tests):
        mine = [t for t in tests if t["case"] == case]
        rivals = dict.fromkeys(t["baseline"] for t in mine if t["method"] == method)
        lines.append(f"| {case} | {method} | " + "; ".join(
            f"{rival}: {cell(mine, method, rival)}" for rival in rivals) + " |")
    return lines


def transfer_table(tests: list[dict]) -> list[str]:
    """The transfer ranker on each held-out kind of a ``stages=[ceiling]`` run (test cells):
    against each rival higher median / significant wins / significant losses, and against
    retrieval how many are lower, the mean paired median difference and a Wilcoxon across the
    cells' paired medians."""
    from dcgait.studies.paper import wilcoxon_p

    lines = ["| held out | vs retrieval | mean paired difference | across cells (Wilcoxon) | "
             "vs random | vs context-free | vs GA |", "|---" * 7 + "|"]
    for kind, name in (("context", "contexts, test"), ("height", "heights the library lacks"),
                       ("robot", "robots the library lacks")):
        mine = [t for t in tests if t["held_out"] == kind and t["split"] == "test"]
        diffs = [float(t["median_difference"]) for t in mine if t["baseline"] == "retrieval"]
        if not diffs:
            continue
        lower = sum(d < 0 for d in diffs)
        others = [cell(mine, "transfer", rival) for rival in ("random", "context_free", "ga")]
        lines.append(f"| {name} ({len(diffs)} cells) | {cell(mine, 'transfer', 'retrieval')} "
                     f"({lower or 'none'} lower) | {statistics.mean(diffs):+.3f} | "
                     f"p = {wilcoxon_p(diffs):.2g} | " + " | ".join(others) + " |")
    return lines


def summary(run: Path, beyond: Path | None = None, held_out: Path | None = None,
            heights: Path | None = None, ceiling: Path | None = None) -> list[str]:
    """The README's table: higher median / significant wins / significant losses per study."""
    figs = read(run / "paired_tests.csv")
    rows = [("Figs. 5-6", "beams", figs, "graphical_model", RIVALS, None)]
    if heights is not None:
        rows.append(("heights the library lacks", "beams", read(heights / "paired_tests.csv"),
                     "graphical_model", RIVALS, None))
    held_run = held_out or run
    if (held_run / "held_out_tests.csv").is_file():
        from dcgait.studies.paper import HELD_OUT_FAMILIES

        choosing, one_query = (v for v, _ in HELD_OUT_FAMILIES.values())
        held = read(held_run / "held_out_tests.csv")
        # a run made before a variant existed has no tests of it: chosen() passes it over
        pick = chosen(held, choosing, "retrieval")
        rows.append(("unseen contexts, test", f"{pick} (chosen on validation)", held, pick,
                     RIVALS, "test"))
        pick = chosen(held, one_query, "retrieval_first")
        rows.append(("unseen contexts, test, one query", f"{pick} (chosen on validation)",
                     held, pick, ("random", "retrieval_first", "context_free_first", "ga"),
                     "test"))
    if (run / "generalization.csv").is_file():
        from dcgait.studies.paper import GENERALIZATION_RIVALS, paired_tests

        gen = [r | {"height": float(r["height"]), "seed": int(r["seed"]),
                    "reward": float(r["reward"]), "chosen": r["chosen"] == "True"}
               for r in read(run / "generalization.csv")]
        tests = [{k: str(v) for k, v in t.items()} for t in
                 paired_tests(gen, "graphical_model", GENERALIZATION_RIVALS)]
        rows.append(("unseen robots", "beams", tests, "graphical_model", RIVALS, None))
    if ceiling is not None and (ceiling / "transfer_tests.csv").is_file():
        tests = read(ceiling / "transfer_tests.csv")
        for kind, study in (("context", "unseen contexts, test"),
                            ("height", "heights the library lacks"), ("robot", "unseen robots")):
            mine = [t for t in tests if t["held_out"] == kind]
            if mine:
                rows.append((study, "transfer ranker (chosen on validation)", mine, "transfer",
                             RIVALS, "test"))
    if beyond is not None:
        tests = read(beyond / "beyond_tests.csv")
        for case, study in (("unseen", "unseen robots, expanded model"),
                            ("damaged", "failed joint, expanded model")):
            rows.append((study, "beams", [t for t in tests if t["case"] == case],
                         "gm_expanded", RIVALS, None))
    lines = ["| study | model | random | retrieval | context-free | GA |", "|---" * 6 + "|"]
    for study, label, tests, method, rivals, split in rows:
        cells = [cell(tests, method, rival, split) for rival in rivals]
        n = len({(t["robot"], t["height"]) for t in tests if t["method"] == method
                 and (split is None or t.get("split") == split)})
        lines.append(f"| {study} ({n} cells) | {label} | " + " | ".join(cells) + " |")
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path, nargs="?", default=Path("results/paper"),
                        help="a dcgait reproduce stages=[paper] run")
    parser.add_argument("beyond", type=Path, nargs="?", help="a stages=[beyond] run")
    parser.add_argument("--held-out", type=Path, help="the leave-one-context-out run to quote")
    parser.add_argument("--heights", type=Path, help="a Figs. 5-6 run at heights the library "
                        "lacks")
    parser.add_argument("--ceiling", type=Path, help="a stages=[ceiling] run (its transfer "
                        "ranker's tests)")
    args = parser.parse_args()
    run, held_run = args.run, args.held_out or args.run
    print("\n".join(medians(read(run / "rollouts.csv"))))
    if args.heights is not None:
        print("\n".join(medians(read(args.heights / "rollouts.csv"))))
    print("| study | model | rival: higher median / significant wins / significant losses |")
    print("|---|---|---|")
    lines = tests_summary("Figs. 5-6", read(run / "paired_tests.csv"))
    if args.heights is not None:
        lines += tests_summary("heights the library lacks",
                               read(args.heights / "paired_tests.csv"))
    if (held_run / "held_out_tests.csv").is_file():
        held = read(held_run / "held_out_tests.csv")
        for split in ("validation", "test"):
            lines += tests_summary(f"leave one context out, {split}", held, split)
    print("\n".join(lines))
    if (held_run / "held_out_rollouts.csv").is_file():
        from dcgait.studies.paper import HELD_OUT_FAMILIES

        pick = chosen(read(held_run / "held_out_tests.csv"),
                      HELD_OUT_FAMILIES["choosing among 8"][0], "retrieval")
        same, cells = same_gait(read(held_run / "held_out_rollouts.csv"), pick, "retrieval")
        print(f"\nleave one context out: {pick} (chosen on validation) kept retrieval's own gait "
              f"in {same} of {cells} contexts")
    if args.beyond is not None:
        print("\n" + "\n".join(beyond_summary(read(args.beyond / "beyond_tests.csv"))))
    if args.ceiling is not None and (args.ceiling / "transfer_tests.csv").is_file():
        print("\n" + "\n".join(transfer_table(read(args.ceiling / "transfer_tests.csv"))))
    print("\nCells with a higher median / significant wins / significant losses (Holm):\n")
    print("\n".join(summary(run, args.beyond, args.held_out, args.heights, args.ceiling)))


if __name__ == "__main__":
    main()
