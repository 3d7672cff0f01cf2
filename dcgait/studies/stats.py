"""The studies' statistics: the one effect statistic every claim is made with, its
uncertainty and power, and the per-cell tests, summaries and ANOVA built on the same rows.

For a method and a rival judged on the same fresh seeds of one cell (a robot and an obstacle
height), the per-seed differences ``d_s = r_method(s) - r_rival(s)`` give the cell's

    effect = mean_s d_s,    95 % CI: percentile bootstrap over seeds (scipy),
    MDE    = the smallest true mean difference a two-sided paired t-test at alpha = 0.05
             detects with 80 % power, n = #seeds, sd = sd_s(d_s) (statsmodels).

Across the cells of one held-out kind the claim is the mean of the cells' effects with a
bootstrap CI over cells, a Wilcoxon signed-rank test across cells (scipy) and the MDE of a
one-sample t-test on the cells' effects. A verdict says what the CI shows: *beats* (the CI
above 0), *loses to* (below 0), else *no detectable difference* with the MDE that bounds what
the data could have shown.

Per cell, :func:`paired_tests` adds a Wilcoxon signed-rank test by seed, Holm-corrected over
the cells of one comparison, whose wins and losses are counted by the effect's sign;
:func:`summarize` gives each kept gait's median with a bootstrap CI, :func:`anova` the
two-way ANOVA of reward on method x height (statsmodels), which says that methods differ,
never which is better.

Rows are the studies' rollout rows (``method``, ``robot``, ``height``, ``phase``, ``chosen``,
``seed``, ``reward``), as written to their CSVs; strings as read back are accepted by the
effect functions.
"""

from __future__ import annotations

import statistics
from dataclasses import asdict, dataclass

import numpy as np

ALPHA = 0.05
POWER = 0.8


@dataclass(frozen=True)
class Effect:
    """A mean difference with its 95 % bootstrap CI and minimum detectable effect.

    Attributes:
        mean: the effect (per cell: mean over seeds; across cells: mean over cells).
        low, high: its 95 % bootstrap confidence interval (nan for one observation).
        mde: the smallest true effect detected with 80 % power at alpha 0.05 (inf when
            fewer than two observations or no spread).
        n: seeds (per cell) or cells (across cells).
        sd: standard deviation of what was averaged.
        p: Wilcoxon signed-rank p (two-sided; 1 when every difference is 0; nan when not
            tested).
        higher, lower: observations above and below 0 (seeds or cells).
    """

    mean: float
    low: float
    high: float
    mde: float
    n: int
    sd: float
    p: float
    higher: int
    lower: int

    def verdict(self) -> str:
        """``beats`` / ``loses to`` / ``shows no detectable difference from``, read from the
        CI."""
        if self.low > 0:
            return "beats"
        if self.high < 0:
            return "loses to"
        return "shows no detectable difference from"

    def text(self) -> str:
        """``+0.123 [+0.010, +0.240], MDE 0.150``."""
        return f"{self.mean:+.3f} {self.ci()}, MDE {_mde(self)}"

    def ci(self) -> str:
        """``[+0.010, +0.240]``, or ``[–]`` without one (a single observation)."""
        return "[–]" if np.isnan(self.low) else f"[{self.low:+.3f}, {self.high:+.3f}]"

    def to_dict(self) -> dict:
        return asdict(self)


def mde(sd: float, n: int, alpha: float = ALPHA, power: float = POWER) -> float:
    """Minimum detectable mean difference of a two-sided one-sample (paired) t-test.

    Args:
        sd: standard deviation of the differences.
        n: number of differences.
    """
    from statsmodels.stats.power import TTestPower

    if n < 2 or not sd > 0:
        return float("inf")
    d = TTestPower().solve_power(effect_size=None, nobs=n, alpha=alpha, power=power,
                                 alternative="two-sided")
    return float(np.ravel(d)[0] * sd)


def wilcoxon_p(values) -> float:
    """Two-sided Wilcoxon signed-rank p (scipy; zeros dropped), 1 when every value is 0."""
    from scipy.stats import wilcoxon

    values = np.asarray(values, dtype=float)
    return 1.0 if not np.any(values) else float(wilcoxon(values).pvalue)


def effect(values, resamples: int = 2000, seed: int = 0, test: bool = True) -> Effect:
    """The mean of ``values`` (``n`` differences) with its bootstrap CI, MDE and, with
    ``test``, its Wilcoxon p (else nan: scipy's exact test is the slow part of a report)."""
    from scipy.stats import bootstrap

    values = np.asarray(values, dtype=float)
    if values.size == 0:
        raise ValueError("effect: no paired differences (the method and rival share no seed)")
    mean = float(values.mean())
    if values.size < 2:  # one observation bounds nothing: no CI, so no verdict
        low = high = float("nan")
    elif np.ptp(values) > 0:
        ci = bootstrap((values,), np.mean, confidence_level=0.95, n_resamples=resamples,
                       method="percentile", random_state=seed).confidence_interval
        low, high = float(ci.low), float(ci.high)
    else:
        low = high = mean
    sd = float(values.std(ddof=1)) if values.size > 1 else 0.0
    return Effect(mean, low, high, mde(sd, values.size), int(values.size), sd,
                  wilcoxon_p(values) if test else float("nan"), int((values > 0).sum()),
                  int((values < 0).sum()))


def kept_rewards(rows: list[dict], phase: str = "fresh") -> dict[tuple, dict[int, float]]:
    """``(robot, height, method)`` to the kept gait's reward by seed, on ``phase`` rollouts."""
    kept: dict[tuple, dict[int, float]] = {}
    for r in rows:
        if str(r["chosen"]) == "True" and r.get("phase", phase) == phase:
            key = (r["robot"], float(r["height"]), r["method"])
            kept.setdefault(key, {})[int(r["seed"])] = float(r["reward"])
    return kept


def paired_differences(rows: list[dict], method: str, rival: str, phase: str = "fresh",
                       cells: list[tuple] | None = None) -> dict[tuple, np.ndarray]:
    """Per ``(robot, height)`` cell where both were judged, ``method - rival`` per shared
    seed (seeds ascending), restricted to ``cells`` when given."""
    kept = kept_rewards(rows, phase)
    out = {}
    for robot, height, m in sorted(kept):
        if m != method or (robot, height, rival) not in kept:
            continue
        if cells is not None and (robot, height) not in cells:
            continue
        ours, theirs = kept[(robot, height, method)], kept[(robot, height, rival)]
        seeds = sorted(set(ours) & set(theirs))
        if seeds:
            out[(robot, height)] = np.array([ours[s] - theirs[s] for s in seeds])
    return out


@dataclass(frozen=True)
class Comparison:
    """A method against a rival over the cells of one study: per cell and across cells.

    Attributes:
        method, rival: the two methods' names.
        cells: ``(robot, height)`` to the cell's :class:`Effect`.
        across: the cells' effects summarized (:func:`effect` of the per-cell means).
        pooled: every seed's difference of every cell, as one sample (for a claim per robot
            over all its rollouts).
    """

    method: str
    rival: str
    cells: dict[tuple, Effect]
    across: Effect
    pooled: Effect


def compare(rows: list[dict], method: str, rival: str, phase: str = "fresh",
            cells: list[tuple] | None = None, resamples: int = 2000,
            seed: int = 0) -> Comparison | None:
    """``method`` against ``rival`` on their kept gaits' ``phase`` rollouts (None when no
    cell holds both)."""
    diffs = paired_differences(rows, method, rival, phase, cells)
    if not diffs:
        return None
    # the per-cell claims are read from their CIs; the test is across cells
    per_cell = {c: effect(d, resamples, seed, test=False) for c, d in diffs.items()}
    across = effect([e.mean for e in per_cell.values()], resamples, seed)
    pooled = effect(np.concatenate(list(diffs.values())), resamples, seed)
    return Comparison(method, rival, per_cell, across, pooled)


def effects_section(title: str, comparisons: list[Comparison], labels: dict[str, str],
                    note: str = "") -> list[str]:
    """A report section (markdown lines): per cell and across cells, effect [CI], MDE."""
    lines = [f"## {title}", "",
             "Effect: the mean over fresh seeds of the paired difference (method − rival on the "
             "same seeds), with its 95 % bootstrap CI; MDE: the smallest true effect a paired "
             "t-test at α = 0.05 detects with 80 % power, from the cell's own paired SD. Across "
             "cells: the mean of the cells' effects, bootstrap CI over cells, Wilcoxon "
             "signed-rank p across cells, and the MDE of a test across cells." + (
                 f" {note}" if note else ""), ""]
    for c in comparisons:
        lines += [f"**{labels.get(c.method, c.method)} vs {labels.get(c.rival, c.rival)}**: "
                  f"across {c.across.n} cells {c.across.text()}, Wilcoxon p = "
                  f"{c.across.p:.3g}; higher in {c.across.higher}, lower in "
                  f"{c.across.lower}: it {c.across.verdict()} "
                  f"{labels.get(c.rival, c.rival)}.", "",
                  "| cell | effect | 95 % CI | MDE | seeds | paired SD |",
                  "|---|---|---|---|---|---|"]
        lines += [f"| {robot} {height:.3f} m | {e.mean:+.3f} | {e.ci()} | {_mde(e)} | {e.n} | "
                  f"{e.sd:.3f} |"
                  for (robot, height), e in c.cells.items()]
        lines.append("")
    return lines


def _mde(e: Effect) -> str:
    # no spread: every paired difference equal (the same gait on both sides), no test possible
    return f"{e.mde:.3f}" if np.isfinite(e.mde) else "–"


def _in_phase(row: dict, phase: str | None) -> bool:
    return phase is None or row.get("phase") == phase


def paired_tests(rows: list[dict], method: str, baselines: tuple[str, ...],
                 phase: str | None = "fresh") -> list[dict]:
    """Per (robot, height) cell, ``method``'s kept gait against each baseline's on the same
    seeds: the effect (mean paired difference, :func:`effect`) with its
    bootstrap CI and MDE, and scipy's Wilcoxon signed-rank test (two-sided), Holm-corrected
    across the cells of each baseline (statsmodels). A cell counts as a win only with
    ``holm_p < 0.05`` and a positive effect.
    """
    from statsmodels.stats.multitest import multipletests

    kept: dict[tuple, dict[int, float]] = {}
    for r in rows:
        if r["chosen"] and _in_phase(r, phase):
            kept.setdefault((r["robot"], r["height"], r["method"]), {})[r["seed"]] = r["reward"]
    out = []
    for baseline in baselines:
        cells = sorted({(robot, h) for robot, h, m in kept if m == method
                        and (robot, h, baseline) in kept})
        tests = []
        for robot, height in cells:
            ours, theirs = kept[(robot, height, method)], kept[(robot, height, baseline)]
            seeds = sorted(set(ours) & set(theirs))
            e = effect([ours[s] - theirs[s] for s in seeds])
            tests.append({"robot": robot, "height": height, "method": method,
                          "baseline": baseline, "effect": e.mean, "ci_low": e.low,
                          "ci_high": e.high, "mde": e.mde, "p": e.p, "n": e.n})
        if tests:
            holm = multipletests([t["p"] for t in tests], method="holm")[1]
            for t, q in zip(tests, holm):
                t["holm_p"] = float(q)
                t["win"] = bool(q < 0.05 and t["effect"] > 0)
                t["loss"] = bool(q < 0.05 and t["effect"] < 0)
        out += tests
    return out


def resolution(rollouts: int, cells: int) -> str:
    """What the paired tests can resolve: the smallest two-sided Wilcoxon p of ``rollouts``
    pairs against the first Holm threshold over ``cells``."""
    smallest, needed = 2.0 / 2 ** rollouts, 0.05 / cells
    verdict = "can" if smallest < needed else "cannot"
    return (f"With {rollouts} paired rollouts the smallest two-sided Wilcoxon p is "
            f"{smallest:.4f}; Holm over {cells} cells needs p < {needed:.4f} for a first win, so "
            f"this protocol {verdict} declare a significant win in any cell.")


def summarize(rows: list[dict], resamples: int = 2000, seed: int = 0,
              phase: str | None = None) -> list[dict]:
    """Median and 95 % bootstrap CI (scipy) of the kept candidate's rewards per cell, on the
    ``phase`` rollouts only when given (``fresh``: seeds no selection saw; ``protocol``: the
    choosing ones)."""
    from scipy.stats import bootstrap

    cells: dict[tuple, list[float]] = {}
    for r in rows:
        if r["chosen"] and _in_phase(r, phase):
            cells.setdefault((r["robot"], r["method"], r["height"]), []).append(r["reward"])
    out = []
    for (robot, method, height), rewards in sorted(cells.items()):
        values = np.asarray(rewards)
        if np.ptp(values) > 0:
            ci = bootstrap((values,), np.median, confidence_level=0.95, n_resamples=resamples,
                           method="percentile", random_state=seed).confidence_interval
            low, high = float(ci.low), float(ci.high)
        else:
            low = high = float(values[0])
        out.append({"robot": robot, "method": method, "height": height,
                    "median": float(np.median(values)), "ci_low": low, "ci_high": high,
                    "n": len(values)})
    return out


def anova(rows: list[dict], robot: str, methods: tuple[str, ...],
          phase: str | None = None):
    """Two-way ANOVA (type II) of reward on method x height with interaction (statsmodels),
    over ``methods``, on the kept gaits' ``phase`` rollouts."""
    import pandas as pd
    import statsmodels.api as sm
    from statsmodels.formula.api import ols

    frame = pd.DataFrame([r for r in rows if r["chosen"] and r["robot"] == robot
                          and r["method"] in methods
                          and _in_phase(r, phase)])
    fit = ols("reward ~ C(method) * C(height)", data=frame).fit()
    return sm.stats.anova_lm(fit, typ=2)


def median_of(rows: list[dict], phase: str | None = None, **match) -> float:
    """Median reward of the kept gait's rollouts (of ``phase`` only, when given) in the rows
    matching ``match``."""
    values = [r["reward"] for r in rows if r["chosen"] and _in_phase(r, phase)
              and all(r[k] == v for k, v in match.items())]
    return float(statistics.median(values)) if values else float("nan")
