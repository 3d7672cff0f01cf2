"""The tables and claims the README, docs/results.md and the reports quote, from the rollouts.

    python scripts/results_tables.py                 # print them for the committed results/
    python scripts/results_tables.py --write         # and rewrite their marked blocks
    python scripts/results_tables.py outputs/<run>   # one `dcgait reproduce` run's folder

Prints the fresh-rollout medians of every method per robot and height of each Figs. 5-6 run,
then every block :func:`dcgait.studies.claims.claims` generates: the summary of every
held-out kind (the model's effect against each rival across cells, its CI and MDE, and the
claim sentences), the library's cross-fitted headroom, and each study's effects section.
``--write`` replaces the ``<!-- claims:NAME -->`` blocks of README.md, docs/results.md and
each study's ``report.md`` under the folder with what it prints (atomically).
"""

from __future__ import annotations

import argparse
import statistics
import sys
from collections import defaultdict
from pathlib import Path

from dcgait.studies.claims import DOCUMENTS, claims, layout, read_rows, refresh

REPO = Path(__file__).resolve().parent.parent
METHODS = {"ga": "GA", "random": "random", "graphical_model": "**model**",
           "graphical_model_screened": "model, screened", "retrieval": "retrieval",
           "context_free": "context-free", "ga_snapped": "GA on grid"}


def medians(rows: list[dict]) -> list[str]:
    """Per robot, the fresh median of every method's kept gait at every height."""
    kept = defaultdict(list)
    for r in rows:
        if r["phase"] == "fresh" and r["chosen"] == "True":
            kept[(r["robot"], r["height"], r["method"])].append(r["reward"])
    lines = []
    for robot in sorted({k[0] for k in kept}, key=lambda name: name != "normal"):
        methods = [m for m in METHODS if any(k[0] == robot and k[2] == m for k in kept)]
        lines += [f"| {robot}: height (m) | " + " | ".join(METHODS[m] for m in methods) + " |",
                  "|---" * (len(methods) + 1) + "|"]
        for height in sorted({k[1] for k in kept if k[0] == robot}):
            lines.append(f"| {height:.3f} | " + " | ".join(
                f"{statistics.median(kept[(robot, height, m)]):.3f}" for m in methods) + " |")
        lines.append("")
    return lines


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("root", type=Path, nargs="?", default=REPO / "results",
                        help="the committed results/ (default) or one reproduce run's folder")
    parser.add_argument("--write", action="store_true",
                        help="rewrite the marked blocks of the files that quote them")
    args = parser.parse_args()
    if not args.root.is_dir():
        print(f"error: {args.root} is not a folder of results", file=sys.stderr)
        return 2
    paths = layout(args.root)
    for key in ("paper", "heights"):
        if paths[key].is_file():
            print("\n".join(medians(read_rows(paths[key]))))
    committed = args.root.resolve() == (REPO / "results").resolve()
    documents = tuple(REPO / d for d in DOCUMENTS) if committed else ()
    blocks = refresh(args.root, documents) if args.write else claims(args.root)
    for name, lines in blocks.items():
        print(f"<!-- claims:{name} -->\n" + "\n".join(lines) + f"\n<!-- /claims:{name} -->\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
