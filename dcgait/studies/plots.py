"""The studies' figures (matplotlib PNGs): Figs. 5-6, sample efficiency, the beyond cells."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .beyond import DAMAGED_METHODS, UNSEEN_METHODS
from .beyond import LABELS as BEYOND_LABELS
from .paper import BASELINES, LABELS, METHODS, SCREENED_METHODS


def plot_figure(summary: list[dict], robot: str, path: Path) -> Path:
    """Figs. 5–6: median reward with 95 % CI per method at each obstacle height; the paper's
    four methods on the left, the model against the library's own answers on the right.
    Heights sit at even spacing (their values on the ticks), methods side by side."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    mine = [s for s in summary if s["robot"] == robot]
    heights = sorted({s["height"] for s in mine})
    every = METHODS + SCREENED_METHODS + BASELINES
    colors = {m: plt.get_cmap("tab10")(i % 10) for i, m in enumerate(every)}
    panels = [("the paper's methods", METHODS),
              ("against the library's own answers",
               ("graphical_model",) + SCREENED_METHODS[:1] + BASELINES + ("ga",))]
    panels = [(title, [m for m in methods if any(s["method"] == m for s in mine)])
              for title, methods in panels]
    panels = [(title, methods) for title, methods in panels if methods]
    fig, axes = plt.subplots(1, len(panels), figsize=(6.0 * len(panels), 4.2), sharey=True,
                             squeeze=False)
    for ax, (title, methods) in zip(axes[0], panels):
        spread = 0.7 / max(1, len(methods))
        for k, method in enumerate(methods):
            cells = {c["height"]: c for c in mine if c["method"] == method}
            x = np.array([i for i, h in enumerate(heights) if h in cells], dtype=float)
            x += (k - (len(methods) - 1) / 2) * spread
            c = [cells[h] for h in heights if h in cells]
            med = np.array([v["median"] for v in c])
            err = np.array([[v["median"] - v["ci_low"] for v in c],
                            [v["ci_high"] - v["median"] for v in c]])
            ax.errorbar(x, med, yerr=err, marker="o", ms=4, capsize=2, ls="none",
                        label=LABELS[method], color=colors[method])
        ax.set_xticks(range(len(heights)), [f"{h:.3f}" for h in heights])
        ax.set_xlim(-0.6, len(heights) - 0.4)
        ax.set_xlabel("obstacle height (m)")
        ax.set_title(title, fontsize=10)
        ax.axhline(0, color="grey", lw=0.5)
        ax.legend(fontsize=7, loc="best")
    axes[0, 0].set_ylabel("reward (eq. 4) of the kept gait, fresh rollouts")
    fig.suptitle(f"{robot} hexapod: median with 95 % bootstrap CI", fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_efficiency(traces: dict, targets: dict, rollouts_per_candidate: int,
                    path: Path, fresh: dict | None = None, target_label: str = "target",
                    ) -> Path:
    """Best median reward so far against rollouts spent, one panel per (robot, height), the
    panel's target (``targets[key]``) dashed; with
    ``fresh`` (``{key: {method: [(candidates, median), ...]}}``) the incumbents' fresh-seed
    medians as markers in the line's colour."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import FuncFormatter

    keys = sorted(traces)
    cols = min(3, len(keys))
    rows = math.ceil(len(keys) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.2 * rows), squeeze=False)
    for ax, key in zip(axes.flat, keys):
        for method, trace in traces[key].items():
            x = rollouts_per_candidate * (np.arange(len(trace)) + 1)
            line, = ax.plot(x, trace, label=method)
            if fresh and method in fresh.get(key, {}):
                points = np.array(fresh[key][method], dtype=float)
                ax.plot(points[:, 0] * rollouts_per_candidate, points[:, 1], "o", ms=4,
                        color=line.get_color())
        ax.axhline(targets[key], color="k", ls="--", lw=0.8, label=target_label)
        ax.set_title(f"{key[0]}, {key[1]:.3f} m", fontsize=9)
        ax.set_xscale("log")
        ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        ax.xaxis.set_minor_formatter(FuncFormatter(
            lambda v, _: f"{v:g}" if f"{v:g}"[0] in "25" else ""))  # 2, 5, 20, 50 only
        ax.tick_params(axis="x", which="minor", labelsize=7)
        ax.set_xlabel("rollouts")
        ax.set_ylabel("best median reward")
    axes.flat[0].legend(fontsize=7, title="lines: choosing rollouts\ndots: fresh rollouts"
                        if fresh else None, title_fontsize=6)
    for ax in list(axes.flat)[len(keys):]:
        ax.set_visible(False)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_cells(summary: list[dict], rows: list[dict], case: str, path, methods=None):
    """One panel per robot of ``case``: median reward (95 % CI) of each method over height
    (``methods``: default the Figs. 5-6 protocol's methods of the case)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    methods = methods or (UNSEEN_METHODS if case == "unseen" else DAMAGED_METHODS)
    robots = list(dict.fromkeys(r["robot"] for r in rows if r["case"] == case))
    cols = min(2, len(robots))
    nrows = -(-len(robots) // cols)
    fig, axes = plt.subplots(nrows, cols, figsize=(max(5.2 * cols, 8.5), 3.4 * nrows + 1.0),
                             squeeze=False)
    spread = 0.004 / len(methods)  # dodge the methods around each height
    for ax, robot in zip(axes.flat, robots):
        for k, method in enumerate(methods):
            cells = sorted((s for s in summary if s["robot"] == robot
                            and s["method"] == method), key=lambda s: s["height"])
            h = np.array([c["height"] for c in cells]) + (k - (len(methods) - 1) / 2) * spread
            med = np.array([c["median"] for c in cells])
            err = np.array([[c["median"] - c["ci_low"] for c in cells],
                            [c["ci_high"] - c["median"] for c in cells]])
            ax.errorbar(h, med, yerr=err, marker="o", capsize=3, label=BEYOND_LABELS[method],
                        color=plt.cm.tab10(k % 10))
        ax.set_title(robot, fontsize=9)
        ax.set_xlabel("obstacle height (m)")
        ax.set_ylabel("reward (eq. 4)")
        ax.axhline(0, color="grey", lw=0.5)
    handles, labels = axes.flat[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=3, fontsize=7, frameon=False)
    for ax in list(axes.flat)[len(robots):]:
        ax.set_visible(False)
    fig.suptitle(("unseen robots" if case == "unseen" else "robots with a failed joint")
                 + ": median of the kept gait on fresh rollouts, 95 % bootstrap CI",
                 fontsize=10)
    fig.tight_layout(rect=(0, 0.9 / (3.4 * nrows + 1.0), 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
