"""The adaptation study's report, generated from its rows (:mod:`dcgait.studies.adapt`):
recovered fractions per arm, condition and trial count; trials to 90 % of an arm's own final
result; dcgait against every other arm across the test cells with the one effect statistic;
the goals, met or not, by how much and where; a figure of fresh medians against trials."""

from __future__ import annotations

import math
import statistics
from collections import defaultdict
from dataclasses import dataclass, field

import numpy as np

from .._io import atomic_write_text
from .adapt_config import CLAIM_TRIALS, PAPER_BEAMS
from .stats import effect

__all__ = ["summarize", "write_report"]

GOALS = {"single leg": 0.9, "two legs": 0.75}
RESAMPLES = 4000


def _median(values) -> float:
    return statistics.median(values) if values else math.nan


def summarize(rows: list[dict]) -> dict:
    """From rollout rows: the intact reference's fresh median per preset, and per
    ``(cell, method, trials)`` the runs' fresh medians (run order), with each cell's
    preset, condition, kind and split."""
    by = defaultdict(list)
    cells, refs = {}, {}
    for r in rows:
        by[(r["robot"], r["method"], int(r["trials"]), int(r["run"]))].append(float(r["reward"]))
        if r["method"] == "intact_reference":
            continue
        cells[r["robot"]] = {"preset": r["preset"], "condition": r["condition"],
                             "kind": r["kind"], "split": r["split"]}
    medians = defaultdict(dict)
    for (cell, method, t, run), v in by.items():
        if method == "intact_reference":
            refs[cell.rsplit("_intact", 1)[0]] = statistics.median(v)
        else:
            medians[(cell, method, t)][run] = statistics.median(v)
    medians = {k: [v[r] for r in sorted(v)] for k, v in medians.items()}
    return {"refs": refs, "medians": medians, "cells": cells}


def _fmt(x: float, digits: int = 2) -> str:
    return "–" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{digits}f}"


@dataclass
class _Report:
    """What every section reads: the study, its rows' summary, and what earlier sections
    computed (``kind_medians``, ``effects``, ``to90``)."""

    study: object
    rows: list[dict]
    refs: dict
    medians: dict
    cells: dict
    kind_medians: dict = field(default_factory=dict)
    effects: dict = field(default_factory=dict)
    to90: dict = field(default_factory=dict)
    goals: list = field(default_factory=list)

    @property
    def c(self):
        return self.study.c

    @property
    def arms(self) -> list[str]:
        return list(self.c.arms)

    @property
    def ts(self) -> list[int]:
        return list(self.c.checkpoints)

    @property
    def test(self) -> list[str]:
        return [n for n in self.cells if self.cells[n]["split"] == "test"]

    @property
    def validation(self) -> list[str]:
        return [n for n in self.cells if self.cells[n]["split"] == "validation"]

    @property
    def groups(self) -> list[tuple[str, list[str]]]:
        """``test`` and, with several robots, each robot's test cells."""
        test = self.test
        presets = list(dict.fromkeys(self.cells[n]["preset"] for n in self.cells))
        return [("test", test)] + ([(f"{p} test", [n for n in test
                                                   if self.cells[n]["preset"] == p])
                                    for p in presets] if len(presets) > 1 else [])

    @property
    def at(self) -> list[int]:
        """The trial counts the claims are made at."""
        return [t for t in self.ts if t in (*CLAIM_TRIALS, 32)] or self.ts[-1:]

    @property
    def goal_trials(self) -> int:
        """The trial count the recovered-fraction goals are read at: 16 (the issue's budget)
        where it was judged, else the last."""
        return 16 if 16 in self.ts else self.ts[-1]

    def runs(self, cell, arm, t) -> list[float]:
        return self.medians.get((cell, arm, t), [])

    def ceiling(self, cell) -> float:
        """The damage ceiling's fresh median in ``cell`` as a fraction of this study's
        reference (nan when the study was given none)."""
        return self._fraction(cell, self.study.ceilings.get(cell))

    def ga(self, cell) -> float:
        """The GA from scratch on the damaged robot (``scripts/damage_ga.py``), its fresh
        median in ``cell`` as a fraction of this study's reference (nan where it did not run)."""
        return self._fraction(cell, self.study.ga_ceilings.get(cell))

    def _fraction(self, cell, value) -> float:
        ref = self.refs.get(self.cells[cell]["preset"])
        return value / ref if value is not None and ref else math.nan

    def recovered(self, cell, arm, t) -> float:
        ref = self.refs.get(self.cells[cell]["preset"])
        v = self.runs(cell, arm, t)
        return float(np.mean(v)) / ref if v and ref else math.nan


KINDS = ("single leg", "two legs", "other")


def write_report(study, rows: list[dict]) -> dict:
    """Write ``report.md`` and ``adapt.png`` into ``study.out``; returns the summary numbers
    (recovered fractions, effects, goals) the README's paragraph is made of."""
    s = summarize(rows)
    r = _Report(study, rows, s["refs"], s["medians"], s["cells"])
    lines = ["# Adaptation to damage: recovered fractions and effects",
             "", "Generated by `dcgait.studies.adapt` from `rollouts.csv` (every fresh rollout); "
             "numbers here are never typed.", ""]
    for section in (_design, _validation, _fractions, _by_arm, _trials_to_90, _effects,
                    _goals, _cost):
        lines += section(r)
    figure = _figure(study, s, r.test, r.arms, r.ts)
    if figure:
        lines += [f"![fresh median against trials]({figure.name})", ""]
    atomic_write_text(study.out / "report.md", "\n".join(lines) + "\n")
    _readme(study, r.kind_medians, r.effects, r.test, r.arms, r.ts, r.at)
    return {"kind_medians": {"|".join(map(str, k)): v for k, v in r.kind_medians.items()},
            "effects": {"|".join(map(str, k)): e.to_dict() for k, e in r.effects.items()},
            "to90": r.to90, "goals_met": r.goals}


def _design(r: _Report) -> list[str]:
    c, state = r.c, r.study.state
    choice = state.get("choice") or {}
    validation = r.validation
    return ["## Design", "",
            f"- Cells: damage set `{c.damage_set}` on flat ground, robots "
            f"{', '.join(c.robots)}; {len(r.cells)} cells judged so far "
            f"({len(validation)} validation: {', '.join(validation) or 'none'}; "
            f"{len(r.test)} test).",
            f"- Budget: {c.trials} trials (rollouts on the damaged robot) per run; "
            f"{c.runs} independent runs per arm and cell; the recommended gait after "
            f"{', '.join(map(str, r.ts))} trials judged on {c.fresh_rollouts} fresh rollouts "
            f"(seeds {c.seed + 9_000_000}+, the same for every arm, no arm's trials used "
            f"them).",
            "- Reference: " + "; ".join(
                f"{p}: {state['references'][p]['label']} (chosen on "
                f"{c.reference_rollouts} selection rollouts among "
                + ", ".join(f"{k} {v:.3f}" for k, v in
                            state['references'][p]['selection_medians'].items())
                + f"), fresh median on the intact robot {r.refs[p]:.3f}"
                for p in sorted(r.refs)) + ".",
            "- Maps (IT&E's prior, the learned prior's candidates): " + _maps(r) + ".",
            "- Recovered fraction: an arm's fresh median on the damaged robot (mean over "
            "runs) / the reference's fresh median on the intact robot.",
            f"- Arms: dcgait = `Adaptation` with design `{choice.get('design', '?')}` "
            f"({_design_text(c, choice.get('design'))}; otherwise local_weight "
            f"{c.local_weight}, refine {c.refine}, noise_sd {c.noise_sd}, κ {c.kappa}, no "
            f"stop); ite = `ITEPrior` over the "
            f"repertoire, local_weight 0, refine 0, κ {c.kappa}, stop at "
            f"{c.ite_stop_ratio} × the highest prediction, noise_sd {c.noise_sd} (our "
            f"rollouts' noise, not IT&E's 0.001); retrieval = the {c.retrieved} nearest "
            f"library contexts' gaits with dcgait's BO; random = uniform gaits, the best "
            f"trial recommended; cma = CMA-ES from the pre-damage gait (σ {c.cma_sigma} "
            f"in the unit cube, default population), the best trial recommended; "
            f"pre_damage = the reference gait, unchanged" + _paper_text(c, "the damaged robot")
            + ".", ""]


def _maps(r: _Report) -> str:
    """The maps the last invocation that ran trials used (a report rewritten later may find
    other files); the loaded ones where no invocation recorded its maps."""
    ran = [i for i in r.study.state.get("invocations", []) if "maps" in i]
    ran = ran[-1] if ran else {"maps": {p: {"elites": len(m), "best": float(m.rewards.max())}
                                        for p, m in r.study.maps.items()},
                               "repertoires": r.study.provenance.get("repertoires", {})}
    return "; ".join(f"{p}: {m['elites']} elites, best simulated reward {m['best']:.3f}"
                     + (f", sha256 {ran['repertoires'][p][:12]}"
                        if p in ran.get("repertoires", {}) else "")
                     for p, m in ran["maps"].items())


def _validation(r: _Report) -> list[str]:
    """The designs dcgait chose among, scored on the validation cells."""
    c, ts = r.c, r.ts
    choice = r.study.state.get("choice") or {}
    if not choice.get("scores"):
        return []
    if not choice["cells"]:
        return ["### dcgait's design", "", f"Fixed, not chosen on this study's cells (it has no "
                f"validation cells): `{choice['design']}`, {_design_text(c, choice['design'])}.",
                ""]
    unused = [n for n in r.validation if n not in choice["cells"]]
    validation = [n for n in r.validation if n in choice["cells"]]
    lines = ["### Validation: dcgait's design", "",
             f"Chosen on the validation cells ({', '.join(choice['cells'])}) by the "
             f"mean fresh median over their runs at {', '.join(map(str, choice['at']))} "
             f"trials; the test cells were not looked at.", "",
             "| design | settings | rollouts per trial | score | " + " | ".join(
                 f"{n} @{ts[-1]}" for n in validation) + " |",
             "|---|---|---|---|" + "---|" * len(validation)]
    runs = choice["runs"]  # the choice's; runs added later extend the arms, not the choice
    for d, score in choice["scores"].items():
        spec = c.designs[d]
        per = [_fmt(float(np.mean(r.runs(n, f"design:{d}", ts[-1])[:runs])), 3)
               if r.runs(n, f"design:{d}", ts[-1]) else "–" for n in validation]
        mark = " (chosen)" if d == choice["design"] else ""
        lines.append(f"| {d}{mark} | {_design_text(c, d)} | {spec['rollouts']} | "
                     f"{score:.3f} | " + " | ".join(per) + " |")
    return lines + ["", f"Validation scores rest on {len(validation)} cells × "
                    f"{runs} runs: differences below ~0.1–0.2 are within their noise."
                    + (f" The validation conditions of robots added after the choice "
                       f"({', '.join(unused)}) neither chose the design nor enter the claims."
                       if unused else ""), ""]


def _fractions(r: _Report) -> list[str]:
    """A table per trial count (last first): every cell, then the medians per kind; fills
    ``r.kind_medians``."""
    lines = ["## Recovered fraction per condition", ""]
    arms = r.arms
    extra = {name: f for name, f in (("ceiling", r.ceiling), ("GA", r.ga))
             if any(not math.isnan(f(n)) for n in r.cells)}
    if "ceiling" in extra:
        lines += ["The last table's column *ceiling*: the damage ceiling of the "
                  "same maps (their best gait for the damaged robot, found by rolling them out "
                  "on it, `docs/repertoire.md`) over this study's reference.", ""]
    if "GA" in extra:
        lines += ["The last table's column *GA*: the GA from scratch on the damaged robot "
                  "with the library's budget (`scripts/damage_ga.py`, `results/damage_ga/`), "
                  "judged on the same fresh seeds, over this study's reference; — where it "
                  "did not run.", ""]
    for t in reversed(r.ts):
        shown = extra if t == r.ts[-1] else {}
        lines += [f"### After {t} trial{'s' if t > 1 else ''}", "",
                  "| cell | split | kind | " + " | ".join([*arms, *shown]) + " |",
                  "|---|---|---|" + "---|" * (len(arms) + len(shown))]
        for n in r.cells:
            lines.append(f"| {n} | {r.cells[n]['split']} | {r.cells[n]['kind']} | "
                         + " | ".join([_fmt(r.recovered(n, a, t)) for a in arms]
                                      + [_fmt(f(n)) for f in shown.values()]) + " |")
        for group, group_cells in r.groups:
            for kind in KINDS:
                members = [n for n in group_cells if r.cells[n]["kind"] == kind]
                if not members:
                    continue
                row = []
                for a in arms:
                    v = [x for x in (r.recovered(n, a, t) for n in members) if not math.isnan(x)]
                    r.kind_medians[(a, t, kind, group)] = _median(v)
                    row.append(_fmt(r.kind_medians[(a, t, kind, group)]))
                for f in shown.values():
                    row.append(_fmt(_median([x for x in map(f, members)
                                             if not math.isnan(x)])))
                lines.append(f"| **median, {group} {kind} ({len(members)})** | | | "
                             + " | ".join(row) + " |")
        lines.append("")
    return lines


def _by_arm(r: _Report) -> list[str]:
    ts = r.ts
    lines = ["## Median recovered fraction over the test cells, by arm and trials", "",
             "| arm | cells | kind | " + " | ".join(f"{t} trials" for t in ts) + " |",
             "|---|---|---|" + "---|" * len(ts)]
    for group, _ in r.groups:
        for a in r.arms:
            for kind in KINDS:
                if (a, ts[-1], kind, group) in r.kind_medians:
                    lines.append(f"| {a} | {group} | {kind} | " + " | ".join(
                        _fmt(r.kind_medians.get((a, t, kind, group), math.nan)) for t in ts)
                        + " |")
    return lines + [""]


def _trials_to_90(r: _Report) -> list[str]:
    """Per arm, the median trials to 90 % of its own final result; fills ``r.to90``."""
    ts = r.ts
    lines = ["## Trials to reach 90 % of its own final result", "",
             f"Per test cell and run: the fewest judged trial counts ({', '.join(map(str, ts))}) "
             f"whose fresh median reaches 0.9 × the run's {ts[-1]}-trial fresh median "
             "(runs whose final median is not positive are left out); the median over them.",
             "The last column: the trials a run had spent when it made its final "
             "recommendation (IT&E stops by its rule; the others spend the budget).",
             "", "| arm | median trials | runs counted | trials spent, median |",
             "|---|---|---|---|"]
    spent = defaultdict(list)
    for row in r.rows:
        if row["method"] in r.arms and int(row["trials"]) == ts[-1] and row["split"] == "test":
            spent[row["method"]].append((row["robot"], row["run"], int(row["used"])))
    for a in r.arms:
        counts = []
        for n in r.test:
            for run, f in enumerate(r.runs(n, a, ts[-1])):
                if f > 0:
                    counts.append(next(t for t in ts if r.runs(n, a, t)[run] >= 0.9 * f))
        r.to90[a] = _median(counts)
        used = [u for _, _, u in set(spent[a])]
        lines.append(f"| {a} | {_fmt(r.to90[a], 1)} | {len(counts)} | "
                     f"{_fmt(_median(used), 1)} |")
    return lines + [""]


def _effects(r: _Report) -> list[str]:
    """dcgait against each rival across cells at the claim trial counts; fills
    ``r.effects``."""
    if "dcgait" not in r.arms:
        return []
    lines = ["## dcgait against each arm, across the test cells", "",
             "Per cell: the mean over runs of dcgait's fresh median minus the mean over "
             "runs of the rival's (runs are independent, so not paired; every gait is "
             "judged on the same fresh seeds). Across cells: the mean of the cells' "
             "effects, its percentile-bootstrap 95 % CI over cells, the MDE (80 % power) "
             "and a Wilcoxon signed-rank p across cells; the verdict is read from the CI.",
             "", "| cells | rival | trials | effect [95 % CI], MDE | cells dcgait higher "
             "/ lower | Wilcoxon p | verdict |", "|---|---|---|---|---|---|---|"]
    for group, group_cells in r.groups:
        for rival in r.arms:
            if rival == "dcgait":
                continue
            for t in r.at:
                diffs = [float(np.mean(r.runs(n, "dcgait", t)) - np.mean(r.runs(n, rival, t)))
                         for n in group_cells if r.runs(n, "dcgait", t) and r.runs(n, rival, t)]
                if not diffs:
                    continue
                e = effect(diffs, RESAMPLES)
                r.effects[(rival, t, group)] = e
                lines.append(effect_row(group, rival, t, e))
    return lines + [""]


def effect_row(group: str, rival: str, t: int, e) -> str:
    """A row of an effects table: ``| cells (n) | rival | trials | effect [CI], MDE |
    higher / lower | Wilcoxon p | verdict |``."""
    return (f"| {group} ({e.n}) | {rival} | {t} | {e.text()} | {e.higher} / {e.lower} | "
            f"{e.p:.3f} | dcgait {e.verdict()} {rival} |")


def _goals(r: _Report) -> list[str]:
    """The issue's goals, met or not, by how much and in which cells; fills ``r.goals``."""
    lines = ["## The issue's goals", ""]
    arms, ts, test, final = r.arms, r.ts, r.test, r.goal_trials
    for kind, goal in GOALS.items():
        value = r.kind_medians.get(("dcgait", final, kind, "test"))
        if value is None or math.isnan(value):
            continue
        members = [n for n in test if r.cells[n]["kind"] == kind]
        short = [f"{n} {r.recovered(n, 'dcgait', final):.2f}" for n in members
                 if r.recovered(n, "dcgait", final) < goal]
        met = value >= goal
        r.goals.append(met)
        # what any arm's recommendation reached there (picked on the judging rollouts, so
        # optimistic): whether a gait that good was found at all within the budget
        reach = {n: max((r.recovered(n, a, t) for a in arms for t in ts
                         if not math.isnan(r.recovered(n, a, t))), default=math.nan)
                 for n in members}
        reach_median = _median([v for v in reach.values() if not math.isnan(v)])
        lines.append(f"- dcgait's median recovered fraction over the {len(members)} test "
                     f"{kind} cells after {final} trials: {value:.2f} (goal ≥ {goal}) — "
                     + ("**met**" if met else f"**not met**, short by {goal - value:.2f}")
                     + (f"; below the goal: {', '.join(short)}" if short else "")
                     + f". The best any arm's recommendation reached in these cells at any "
                     f"trial count (optimistic: picked on the judging rollouts) has median "
                     f"{_fmt(reach_median)}, reaching the goal in "
                     f"{sum(v >= goal for v in reach.values())} of {len(members)} cells."
                     + _ceiling_sentence(r, members, goal) + _ga_sentence(r, members, goal))
    if "dcgait" in arms and math.isfinite(r.to90.get("dcgait", math.nan)):
        met = r.to90["dcgait"] <= 8
        lines.append(f"- dcgait's median trials to 90 % of its own {ts[-1]}-trial result: "
                     f"{r.to90['dcgait']:.1f} (goal ≤ 8) — " + ("**met**" if met else
                                                             "**not met**") + ".")
    for rival in arms:
        if rival != "dcgait":
            lines += [_rival_goal(r, rival, t) for t in r.at
                      if r.effects.get((rival, t, "test")) is not None]
    return lines + [""]


def _ceiling_sentence(r: _Report, members: list[str], goal: float) -> str:
    """What the maps themselves hold there: the damage ceiling's median and its count at the
    goal (empty without ceilings)."""
    values = [x for x in map(r.ceiling, members) if not math.isnan(x)]
    if not values:
        return ""
    median = _median(values)
    return (f" The maps' damage ceiling there (their best gait for each damaged robot, found "
            f"by rollouts on it) has median "
            f"{median:.2f}, at the goal in {sum(v >= goal for v in values)} of "
            f"{len(values)} cells: " + ("the goal asks the trials for more than the maps hold."
                                        if median < goal else "the maps hold gaits at the "
                                        "goal that the trials did not find."))


def _ga_sentence(r: _Report, members: list[str], goal: float) -> str:
    """What the GA from scratch reaches on the damaged robots of ``members`` it ran on
    (empty where it ran on none)."""
    values = [x for x in map(r.ga, members) if not math.isnan(x)]
    if not values:
        return ""
    median = _median(values)
    return (f" The GA from scratch on the damaged robot, with the library's budget, reaches a "
            f"median {median:.2f} in the {len(values)} of these cells it ran on, the goal in "
            f"{sum(v >= goal for v in values)}"
            + (": the GA itself found no gait that walks that well there." if median < goal
               else "."))


def _rival_goal(r: _Report, rival: str, t: int) -> str:
    """dcgait ≥ IT&E, or dcgait > another rival (CI above 0), at ``t`` trials."""
    e = r.effects[(rival, t, "test")]
    if rival == "ite":
        ok = not e.high < 0 and e.mean >= 0
        want = "dcgait ≥ IT&E"
    else:
        ok = e.low > 0
        want = f"dcgait > {rival} (CI above 0)"
    where = ""
    if not ok:
        worse = [n for n in r.test if r.runs(n, "dcgait", t) and r.runs(n, rival, t)
                 and np.mean(r.runs(n, "dcgait", t)) < np.mean(r.runs(n, rival, t))]
        where = f"; cells where dcgait is lower: {', '.join(worse) or 'none'}"
    if ok and rival == "ite" and not e.low > 0:
        status = "**met in direction only** (the CI includes 0: not shown higher)"
    else:
        status = "**met**" if ok else "**not met**"
    return f"- {want} at {t} trials: {e.text()} — {status}{where}."


def _cost(r: _Report) -> list[str]:
    c, state = r.c, r.study.state
    rollouts = sum(rec.get("rollouts", 0) for rec in state["records"].values())
    judged = len(state["judged"]) * c.fresh_rollouts
    return ["## Cost", "",
            f"- {len(state['records'])} (cell, arm, run) records; {rollouts} rollouts in "
            f"trials and judgements together, of which {judged} judging "
            f"{len(state['judged'])} distinct (cell, gait) pairs (the judgement is cached); "
            f"{state['seconds'] / 60:.1f} minutes of study time, wall clock (the reference's "
            "selection included; the evaluator each invocation ran with: provenance.json).",
            f"- Planned: {_plan(c, len(r.study.cells))}.", ""]


def _readme(study, kind_medians, effects, test, arms, ts, at) -> None:
    """``readme.md``: the README's paragraph and table, generated like the report."""
    c, choice = study.c, study.state.get("choice") or {}
    shown = [t for t in ts if t in (1, 4, 8, 16, 32)] or ts
    lines = ["| arm | " + " | ".join(f"{k}, {t} trials" for k in ("single leg", "two legs")
                                     for t in shown) + " |",
             "|---|" + "---|" * (2 * len(shown))]
    for a in arms:
        lines.append(f"| {a} | " + " | ".join(
            _fmt(kind_medians.get((a, t, k, "test"), math.nan))
            for k in ("single leg", "two legs") for t in shown) + " |")
    sentences = []
    for rival in ("ite", "retrieval", "random", "pre_damage", "paper"):
        e = effects.get((rival, at[-1], "test"))
        if e is not None:
            sentences.append(f"{e.verdict()} {rival} ({e.text()})")
    how = ("chosen on validation cells" if choice.get("cells") else
           "fixed, not chosen on this study's cells"
           + (f": {study.provenance['config']['note']}"
              if study.provenance.get("config", {}).get("note") else ""))
    paragraph = (f"**Adaptation to damage** (`results/{study.out.name}/`, `dcgait "
                 f"adapt-study`): "
                 f"{len(test)} test cells of the field damage set "
                 f"({', '.join(c.robots)}), {c.runs} runs per arm, every recommendation judged on "
                 f"{c.fresh_rollouts} fresh rollouts; the median recovered fraction (fresh median "
                 f"on the damaged robot / the intact robot's best gait on the intact robot) over "
                 f"the single-leg and two-leg test cells. dcgait (design "
                 f"`{choice.get('design', '?')}`, {how}) after "
                 f"{at[-1]} trials, across the test cells: " + "; ".join(sentences) + ".")
    atomic_write_text(study.out / "readme.md", paragraph + "\n\n" + "\n".join(lines) + "\n")


def _design_text(c, design) -> str:
    if not design:
        return "not yet chosen"
    d = c.designs[design]
    return f"prior {d['prior']}, {d['rollouts']} rollout(s) per trial" + "".join(
        f", {k} {v}" for k, v in d.items() if k not in ("prior", "rollouts"))


def _paper_text(c, subject: str) -> str:
    """The paper arm's entry in a report's list of arms (empty when it did not run)."""
    if "paper" not in c.arms:
        return ""
    return (f"; paper = the paper's protocol in the budget: the expanded factor graph's first "
            f"{PAPER_BEAMS} beams for {subject}, each rolled out "
            f"{max(c.trials // PAPER_BEAMS, 1)} time(s) in turn, the best median so far "
            f"recommended")


def _plan(c, cells: int) -> str:
    arms = len([a for a in c.arms if a != "pre_damage"])
    judged = len(c.checkpoints) - 1  # recommendations repeat: about this many distinct
    per_run = c.trials + judged * c.fresh_rollouts
    validation = len(c.validation) * max(len(c.designs) - 1, 0) * c.runs * per_run
    total = cells * arms * c.runs * per_run + cells * c.fresh_rollouts + validation
    return (f"about {cells} cells × {arms} adapting arms × {c.runs} runs × ({c.trials} trials "
            f"+ ~{judged} distinct recommendations × {c.fresh_rollouts} fresh) + the "
            f"validation designs ≈ {total} rollouts, ~{total * 0.35 / 60:.0f} minutes at "
            "~0.35 s a rollout on one core")


def trial_curves(ax, arms, ts, values) -> None:
    """One line per arm on ``ax``: the mean of ``values(arm, t)`` (a list, one number per
    cell) against trials ``ts`` (log x), with its bootstrap 95 % CI over cells as a band."""
    for i, a in enumerate(arms):
        pts = []
        for t in ts:
            v = values(a, t)
            if v:
                e = effect(v, 1000, test=False)
                lo, hi = (e.mean, e.mean) if math.isnan(e.low) else (e.low, e.high)
                pts.append((t, e.mean, lo, hi))
        if pts:
            t, m, lo, hi = map(list, zip(*pts))
            ax.plot(t, m, marker="o", label=a, color=f"C{i}")
            ax.fill_between(t, lo, hi, alpha=0.15, color=f"C{i}")
    ax.set_xscale("log", base=2)
    ax.set_xticks(ts)
    ax.set_xticklabels([str(t) for t in ts])
    ax.set_ylabel("fresh median reward (eq. 4)")


def _figure(study, s, test, arms, ts):
    """Fresh median of the recommended gait against trials (log x): per arm the mean over
    test cells of the runs' mean, with a bootstrap 95 % CI over cells; the reference."""
    if not test:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    presets = list(dict.fromkeys(s["cells"][n]["preset"] for n in test))
    fig, axes = plt.subplots(1, len(presets), figsize=(6.4 * len(presets), 4), squeeze=False)
    for ax, preset in zip(axes[0], presets):
        members = [n for n in test if s["cells"][n]["preset"] == preset]
        trial_curves(ax, arms, ts, lambda a, t, members=members: [
            float(np.mean(s["medians"][(n, a, t)])) for n in members
            if (n, a, t) in s["medians"]])
        if preset in s["refs"]:
            ax.axhline(s["refs"][preset], ls="--", color="k", label="intact reference")
        ax.set_xlabel("trials on the damaged robot")
        ax.set_title(f"{preset}: mean over {len(members)} test cells, 95 % CI over cells",
                     fontsize=9)
        ax.legend(fontsize=7)
    fig.tight_layout()
    path = study.out / "adapt.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
