"""The paper study's report text (markdown lines), generated from its rows and tests."""

from __future__ import annotations

import numpy as np

from ..seeds import SeedPlan
from .ceiling import (
    CEILING_METHODS,
    CEILING_RANKERS,
    TRANSFER_KINDS,
    TRANSFER_RIVALS,
    transfer_method,
)
from .efficiency import EFFICIENCY_POINTS
from .held_out import HELD_OUT_FAMILIES, HELD_OUT_VARIANTS
from .paper import GENERALIZATION_RIVALS, LABELS, SCREENED_METHODS, ExperimentConfig
from .stats import compare, median_of, resolution, wilcoxon_p


def report(config: ExperimentConfig, rows: list[dict], summary: list[dict], tests: list[dict],
           efficiency_rows: list[dict], generalization: list[dict],
           generalization_tests: list[dict]) -> list[str]:
    """The report's sections on Figs. 5-6, the paired tests, sample efficiency and unseen
    robots (markdown lines), from the study's rows and tests."""
    lines = (_figure_tables(config, rows, summary) + _tests_section(config, tests)
             + _claims_section(config, rows) + _efficiency_section(config, efficiency_rows)
             + _generalization_section(generalization, generalization_tests))
    figures = [f"fig{5 + k}_{robot}.png" for k, robot in enumerate(config.robots)]
    figures += ["efficiency.png"] if efficiency_rows else []
    lines += ["", "Figures: " + ", ".join(f"`{f}`" for f in figures + [
        "filmstrip.png", "limit_cycles.png"]) + ".", ""]
    return lines


def _figure_tables(config: ExperimentConfig, rows: list[dict], summary: list[dict]
                   ) -> list[str]:
    """Figs. 5-6 as tables: each method's fresh median [CI] per robot and height, and how
    optimistic choosing on the judging rollouts would be."""
    methods, plan = config.methods(), SeedPlan(config.seed)
    lines = ["## Figs. 5-6: median reward of the kept candidate on fresh rollouts (95 % "
             "bootstrap CI)", "",
             f"Each method chooses its gait on the protocol's {config.rollouts} rollouts (seeds "
             f"from {config.seed}); the figures are that gait's "
             f"{config.fresh_rollouts or config.rollouts} rollouts on seeds no choice saw (from "
             f"{plan.fresh(1)[0]}).", ""]
    for robot in config.robots:
        lines += [f"### {robot}", "", "| height (m) | " + " | ".join(
            LABELS[m] for m in methods) + " |", "|---" * (len(methods) + 1) + "|"]
        for height in config.heights:
            cells = {s["method"]: s for s in summary if s["robot"] == robot
                     and s["height"] == height}
            lines.append(f"| {height:.3f} | " + " | ".join(
                f"{cells[m]['median']:.3f} [{cells[m]['ci_low']:.3f}, {cells[m]['ci_high']:.3f}]"
                for m in methods) + " |")
        lines.append("")

    optimism = []
    for m in methods:
        gaps = [median_of(rows, "protocol", robot=robot, height=h, method=m)
                - median_of(rows, "fresh", robot=robot, height=h, method=m)
                for robot in config.robots for h in config.heights]
        optimism.append(f"{LABELS[m]} {sum(gaps) / len(gaps):+.3f}")
    lines += ["Choosing on the judging rollouts is optimistic: mean (protocol median - fresh "
              "median) of the kept gait, " + "; ".join(optimism) + ".", ""]
    return lines


def _tests_section(config: ExperimentConfig, tests: list[dict]) -> list[str]:
    """The paired tests per (model, rival): cells, wins, losses, positive effects."""
    lines = ["## What the graphical model adds: paired tests on the fresh rollouts", "",
              "Per cell, the model's kept gait against each rival's on the same seeds "
              "(Wilcoxon signed-rank, two-sided; Holm-corrected across the cells of each "
              "comparison). A win or a loss counts only at Holm p < 0.05.", "",
              "| model | rival | cells | significant wins | significant losses | "
              "effect > 0 |", "|---|---|---|---|---|---|"]
    pairs = list(dict.fromkeys((t["method"], t["baseline"]) for t in tests))
    for method, rival in pairs:
        cells = [t for t in tests if (t["method"], t["baseline"]) == (method, rival)]
        lines.append(f"| {LABELS[method]} | {LABELS[rival]} | {len(cells)} | "
                     f"{sum(t['win'] for t in cells)} | {sum(t['loss'] for t in cells)} | "
                     f"{sum(t['effect'] > 0 for t in cells)} |")
    lines += ["", "Every cell's difference and p-values: `paired_tests.csv`.", "",
              resolution(config.fresh_rollouts or config.rollouts,
                         len(config.robots) * len(config.heights)), ""]
    return lines


def _claims_section(config: ExperimentConfig, rows: list[dict]) -> list[str]:
    """The paper's claims beside the run, each as an effect with its verdict, and what the
    screened methods and the baselines are."""
    plan = SeedPlan(config.seed)
    lines = ["## The paper's claims beside this run (fresh rollouts)", "",
              "Each claim as the effect across heights (mean of the heights' mean paired "
              "differences, 95 % bootstrap CI, MDE) and over every fresh rollout pooled; the "
              "verdict is read from the CI across heights.", ""]
    high = tuple(h for h in config.heights if h >= 0.03)
    claims = (("graphical_model", "random", config.heights, "the model beats random (paper: "
               "only at low heights on the normal robot)"),
              ("ga", "graphical_model", config.heights, "the GA outperforms the model (paper: "
               "yes)"),
              ("ga", "ga_flat", high, "the GA trained with obstacles beats the flat-ground GA "
               "at heights >= 0.03 m (paper: yes)"))
    for robot in config.robots:
        for method, rival, heights, claim in claims:
            found = compare(rows, method, rival, cells=[(robot, h) for h in heights])
            if found is None:
                continue
            a = found.across
            lines.append(f"- **{robot}: {claim}.** Here {LABELS[method]} {a.verdict()} "
                         f"{LABELS[rival]}: across {a.n} heights {a.text()}; over all "
                         f"{found.pooled.n} rollouts {found.pooled.text()}.")
    if config.screen:
        c = config.screen
        lines += ["", f"{LABELS[SCREENED_METHODS[0]]}: {c['proposals']} proposals (the "
                  f"{config.width} beams, then draws from the model's distributions; "
                  f"uniform draws for random) on {c['screen_rollouts']} rollout(s) each (seeds "
                  f"from {plan.screen(1)[0]}), the {c['keep']} best also on the "
                  f"{config.rollouts} protocol rollouts: "
                  f"{c['proposals'] * c['screen_rollouts'] + c['keep'] * config.rollouts} "
                  f"rollouts, the paper's methods {config.width * config.rollouts}."]
    if config.baselines:
        lines += ["", "Baselines: retrieval = the library gaits of the "
                  f"{config.width} nearest contexts (Hamming distance over the model's "
                  "own boolean context features; ties by height, then reward); context-free ="
                  f" the {config.width} most likely joint levels under each parameter's "
                  "level frequencies in the library; GA on the grid = the GA gait snapped to "
                  "the 21 levels (what any model on this grid can at best propose)."]
    lines += ["", "ANOVA (reward ~ method x height, type II, fresh rollouts) per robot over the "
              "paper's four methods: `anova_<robot>.txt`; the paper reports both factors and "
              "their interaction significant (p < 0.01). Over the graphical model and random "
              "alone: `anova_gm_random_<robot>.txt`."]
    return lines


def _efficiency_section(config: ExperimentConfig, efficiency_rows: list[dict]) -> list[str]:
    """Rollouts each method needed to reach 90 % of the GA gait's reward."""
    lines = []
    if efficiency_rows:
        lines += [
            "", "## Sample efficiency (rollouts to reach 90 % of the GA-in-environment reward)",
            "", "Every method's best candidate so far is judged on the "
            f"{config.efficiency_rollouts} rollouts that "
            "chose it (optimistic: the best of many on few rollouts) and, at "
            f"{', '.join(str(c) for c in EFFICIENCY_POINTS)} candidates and the whole budget,"
            " re-rolled on the fresh seeds (`efficiency_fresh.csv`, the dots in "
            "`efficiency.png`); the GA reward is the library gait's fresh median, GA on the "
            "grid the same gait snapped to the 21 levels (fresh median).", "",
            "| robot | height | method | best (choosing rollouts) | best, fresh | GA reward | "
            "GA on the grid | rollouts to 90 % (choosing) | rollouts to 90 % (fresh) |",
            "|---|---|---|---|---|---|---|---|---|"]
    for r in efficiency_rows:
        need, fresh_need = (r[k] if r[k] is not None else "not reached"
                            for k in ("rollouts_to_90pct", "fresh_rollouts_to_90pct"))
        snapped = "–" if r.get("ga_snapped_reward") is None else f"{r['ga_snapped_reward']:.3f}"
        lines.append(f"| {r['robot']} | {r['height']:.3f} | {r['method']} | {r['best']:.3f} | "
                     f"{r['fresh_best']:.3f} | {r['ga_reward']:.3f} | {snapped} | {need} | "
                     f"{fresh_need} |")
    return lines


def _generalization_section(generalization: list[dict], generalization_tests: list[dict]
                            ) -> list[str]:
    """Leave one morphology out: the model against each rival on the held-out robots."""
    lines = []
    if generalization:
        p = {(t["robot"], t["height"], t["baseline"]): t for t in generalization_tests}
        lines += ["", "## Generalization: leave one morphology out", "",
                  "The model retrained without any example of the robot; its beams, random "
                  "sampling, retrieval and the context-free model (both from the rest of the "
                  "library) each chosen on the protocol's rollouts, and the robot's own GA gait "
                  "(the library's, or learned for the height it lacks) on the grid and as is; "
                  "medians of the kept gait on fresh rollouts, p: the model against that rival "
                  "(Wilcoxon by seed, Holm across cells).", "",
                  "| held-out robot | height | graphical model | "
                  + " | ".join(LABELS[m] for m in GENERALIZATION_RIVALS) + " | "
                  + " | ".join(f"p vs {m}" for m in GENERALIZATION_RIVALS) + " |",
                  "|---|---|---" + "|---" * 2 * len(GENERALIZATION_RIVALS) + "|"]
        for robot, height in sorted({(g["robot"], g["height"]) for g in generalization}):
            medians = [median_of(generalization, "fresh", robot=robot, height=height, method=m)
                       for m in ("graphical_model", *GENERALIZATION_RIVALS)]
            ps = [p.get((robot, height, m)) for m in GENERALIZATION_RIVALS]
            lines.append(f"| {robot} | {height:.3f} | " + " | ".join(f"{v:.3f}" for v in medians)
                         + " | " + " | ".join(f"{t['holm_p']:.3g}" if t else "–" for t in ps)
                         + " |")
        lines.append("")
        for rival in GENERALIZATION_RIVALS:
            mine = [t for t in generalization_tests if t["baseline"] == rival]
            lines.append(f"- **unseen robots, graphical model vs {LABELS[rival]}**: significant "
                         f"wins in {sum(t['win'] for t in mine)} of {len(mine)} cells, losses "
                         f"in {sum(t['loss'] for t in mine)}, a positive effect in "
                         f"{sum(t['effect'] > 0 for t in mine)}.")
    return lines


CEILING_LABELS = {"ga": LABELS["ga"],
                  "best_gait_fresh": "the library's best gait on the judging rollouts "
                                     "(optimistic)",
                  "every_gait": "every library gait, chosen on the protocol's rollouts",
                  "graphical_model_gaits": LABELS["graphical_model_gaits"],
                  "retrieval": LABELS["retrieval"]}


def transfer_report(rows: list[dict], split: dict[tuple, str], chosen: tuple,
                    gaps: dict[tuple, float], judged: dict[str, list[dict]],
                    tests: list[dict]) -> list[str]:
    """The transfer ranker: every design's validation figure, then the chosen one cell by
    cell against its rivals on each held-out kind.

    Args:
        rows: :func:`ceiling_choices`'s and :func:`transfer_choices`'s together (the
            designs' validation figures).
        chosen, gaps: :func:`choose_transfer`'s.
        judged, tests: :func:`transfer_tests`'s arguments and result.
    """
    validation = sorted({(r["robot"], r["height"]) for r in rows
                         if split[(r["robot"], r["height"])] == "validation"})
    lines = ["## Which library gait transfers: the transfer ranker", "",
             "Every library gait was also rolled out in every library context on seeds of "
             "their own (the cross-evaluation, `transfer_rollouts.csv`). For a held-out context "
             "the transfer ranker predicts each remaining gait's reward as the mean of its "
             "medians in the other contexts, weighted by a softmax of minus the distance "
             "|Δ height| / height scale + Σ |Δ link length| / length scale, and the protocol's "
             "rollouts choose among its top gaits. Each design's mean over the "
             f"{len(validation)} validation contexts of its fresh median less retrieval's "
             "(from the rollouts above, so no new rollouts); the highest is chosen:", "",
             "| height scale (m) | length scale (m) | top gaits | validation: mean less "
             "retrieval |", "|---|---|---|---|"]
    lines += [f"| {h:g} | {s:g} | {k} | {gaps[(h, s, k)]:+.3f}"
              + (" (chosen)" if (h, s, k) == chosen else "") + " |" for h, s, k in gaps]
    by = {(t["held_out"], t["robot"], t["height"], t["baseline"]): t for t in tests}
    methods = ("transfer", *TRANSFER_RIVALS)
    bullets = []
    for kind, judged_rows in judged.items():
        cells = sorted({(r["robot"], r["height"]) for r in judged_rows},
                       key=lambda c: (kind == "context" and split[c] != "validation", c))
        part = {c: split[c] if kind == "context" else "test" for c in cells}
        lines += ["", f"The chosen design ({transfer_method(chosen)}) on the "
                  f"{TRANSFER_KINDS[kind]}: fresh-rollout medians; Δ: the effect (mean paired "
                  "difference), p: Wilcoxon, Holm over the cells of each split.", "",
                  "| cell | split | " + " | ".join(LABELS[m] for m in methods)
                  + " | vs retrieval: Δ, p | vs random: Δ, p |",
                  "|---|---" + "|---" * (len(methods) + 2) + "|"]
        for robot, height in cells:
            med = [median_of(judged_rows, "fresh", robot=robot, height=height, method=m)
                   for m in methods]
            vs = [by[(kind, robot, height, b)] for b in ("retrieval", "random")]
            lines.append(f"| {robot} {height:.3f} m | {part[(robot, height)]} | "
                         + " | ".join(f"{m:.3f}" for m in med) + " | "
                         + " | ".join(f"{t['effect']:+.3f}, {t['holm_p']:.3f}"
                                      + _mark(t) for t in vs) + " |")
        for name in dict.fromkeys(part.values()):
            mine = [c for c in cells if part[c] == name]
            against = {b: [by[(kind, r, h, b)] for r, h in mine]
                       for b in ("retrieval", "random")}
            diffs = [t["effect"] for t in against["retrieval"]]
            bullets.append(
                f"- **transfer, {TRANSFER_KINDS[kind].split(' (')[0]}"
                + (f", {name}" if kind == "context" else "") + f"** ({len(mine)} cells): "
                f"against retrieval a positive effect in {sum(d > 0 for d in diffs)}, "
                f"lower in {sum(d < 0 for d in diffs)}, equal in {sum(d == 0 for d in diffs)}"
                f" ({_counts(against['retrieval'])}; mean {np.mean(diffs):+.3f}; across the "
                f"cells, each cell's effect one pair, Wilcoxon p = "
                f"{wilcoxon_p(diffs):.3f}); against random higher in "
                f"{sum(t['effect'] > 0 for t in against['random'])} "
                f"({_counts(against['random'])}).")
    return lines + ["", "Significant (Holm p < 0.05): * a win, † a loss.", "", *bullets, ""]


def _mark(test: dict) -> str:
    return " *" if test["win"] else " †" if test["loss"] else ""


def _counts(tests: list[dict]) -> str:
    return (f"{sum(t['win'] for t in tests)} significant wins, "
            f"{sum(t['loss'] for t in tests)} losses")


def ceiling_report(rows: list[dict], tests: list[dict], split: dict[tuple, str]) -> list[str]:
    """The library ceiling, cell by cell, and what it says of re-ranking the library.

    Args:
        rows: :func:`ceiling_choices`'s.
        tests: :func:`ceiling_tests`'s.
        split: (robot, height) to "validation" or "test".
    """
    if not rows:
        return []
    cells = sorted({(r["robot"], r["height"]) for r in rows},
                   key=lambda c: (split[c] != "validation", c))
    kept = {(r["robot"], r["height"], r["method"]): r["candidate"] for r in rows}
    place = {(r["robot"], r["height"], m): r[f"{m}_place"] for r in rows
             if r["method"] == "best_gait_fresh" for m in CEILING_RANKERS}
    low, high = min(r["gaits"] for r in rows), max(r["gaits"] for r in rows)
    gaits = str(low) if low == high else f"{low}–{high}"
    tests = {(t["robot"], t["height"], t["method"]): t for t in tests}
    lines = ["## What choosing among the library's own gaits can reach", "",
             "Every gait of the library but the held-out context's, rolled out on that context "
             "on the protocol's and the fresh seeds (the leave-one-context-out setting): "
             "retrieval and the model's ranking (the library's gaits as built, the variant the "
             "validation contexts chose) choose among their candidates on the protocol's "
             f"rollouts, \"every library gait\" among all of them the same way ({gaits} gaits "
             "on the protocol's rollouts each), and the library's best gait on the judging "
             "rollouts bounds what any choice of one of these gaits can reach (chosen on the "
             "rollouts it is judged on, so optimistic). Fresh-rollout medians; p: paired "
             "Wilcoxon against retrieval, Holm over the cells.", "",
             "| context | split | " + " | ".join(CEILING_LABELS[m] for m in CEILING_METHODS)
             + " | p, every gait | p, best gait | retrieval keeps the best gait |",
             "|---|---" + "|---" * (len(CEILING_METHODS) + 3) + "|"]
    for robot, height in cells:
        med = [median_of(rows, "fresh", robot=robot, height=height, method=m)
               for m in CEILING_METHODS]
        p = [tests[(robot, height, m)]["holm_p"] for m in ("every_gait", "best_gait_fresh")]
        same = kept[(robot, height, "retrieval")] == kept[(robot, height, "best_gait_fresh")]
        lines.append(f"| {robot} {height:.3f} m | {split[(robot, height)]} | "
                     + " | ".join(f"{m:.3f}" for m in med) + " | "
                     + " | ".join(f"{q:.3f}" for q in p) + f" | {'yes' if same else 'no'} |")
    lines.append("")
    for part in ("validation", "test"):
        mine = [c for c in cells if split[c] == part]
        if not mine:
            continue
        wins = {m: sum(tests[(r, h, m)]["win"] for r, h in mine)
                for m in ("every_gait", "best_gait_fresh")}
        gap = {m: compare(rows, m, "retrieval", cells=mine).across.mean
               for m in ("best_gait_fresh", "every_gait", "graphical_model_gaits")}
        same = sum(kept[(r, h, "retrieval")] == kept[(r, h, "best_gait_fresh")]
                   for r, h in mine)
        among = {m: sum(place[(r, h, m)] >= 0 for r, h in mine) for m in CEILING_RANKERS}
        lines.append(
            f"- **{part}** ({len(mine)} contexts): the library's best gait is among "
            f"retrieval's candidates in {among['retrieval']} and the model's in "
            f"{among['graphical_model_gaits']}; retrieval keeps it in "
            f"{same}; the gait of best fresh median is above retrieval's by a mean paired "
            f"difference of "
            f"{gap['best_gait_fresh']:+.3f} ({wins['best_gait_fresh']} significant), an "
            f"optimistic bound: it is chosen on the rollouts that judge it (the cross-fitted "
            f"headroom is below). Choosing among every gait on the protocol's rollouts: "
            f"{gap['every_gait']:+.3f} ({wins['every_gait']} significant wins); the model's "
            f"ranking: {gap['graphical_model_gaits']:+.3f}.")
    return lines + [""]


def held_out_report(rows: list[dict], tests: list[dict]) -> list[str]:
    """Leave one context out: the model variant chosen on the validation contexts against
    the library's own answers on the test contexts, cell by cell."""
    if not rows:
        return []
    shown = ("ga", *HELD_OUT_VARIANTS, "retrieval", "context_free", "random",
             *HELD_OUT_FAMILIES["one query, no rollouts"][0], "retrieval_first")
    lines = ["## Contexts the model never saw: leave one context out", "",
             "Every example of one (robot, height) is removed and the model retrained on the "
             "rest; retrieval and the context-free model answer from the same rest. The "
             "contexts are split once (`experiment.split_seed`): the validation contexts "
             "choose which variant of the model is *the* model, the test contexts judge that "
             "choice. Two families: choosing the best of 8 candidates on the protocol's "
             "rollouts, and the first candidate alone (one query, no rollouts). Fresh-rollout "
             "medians of the kept gait; the held-out GA gait is the reference.", "",
             "| context | split | " + " | ".join(LABELS[m] for m in shown) + " |",
             "|---|---" + "|---" * len(shown) + "|"]
    cells = sorted({(r["robot"], r["height"], r["split"]) for r in rows},
                   key=lambda c: (c[2] != "validation", c[0], c[1]))
    for robot, height, split in cells:
        med = [median_of(rows, "fresh", robot=robot, height=height, method=m) for m in shown]
        lines.append(f"| {robot} {height:.3f} m | {split} | "
                     + " | ".join(f"{m:.3f}" for m in med) + " |")
    lines.append("")

    def verdict(variant: str, rival: str, split: str) -> str:
        mine = [t for t in tests if t["method"] == variant and t["baseline"] == rival
                and t["split"] == split]
        if not mine:
            return "no cells"
        return (f"significant wins in {sum(t['win'] for t in mine)} of {len(mine)} cells, "
                f"losses in {sum(t['loss'] for t in mine)}, a positive effect in "
                f"{sum(t['effect'] > 0 for t in mine)} (mean effect "
                f"{np.mean([t['effect'] for t in mine]):+.3f})")

    for family, (variants, rivals) in HELD_OUT_FAMILIES.items():
        retrieval = rivals[0]

        on_validation = {v: float(np.mean([t["effect"] for t in tests
                                           if t["method"] == v and t["baseline"] == retrieval
                                           and t["split"] == "validation"] or [-np.inf]))
                         for v in variants}
        chosen = max(variants, key=on_validation.get)
        lines += [f"**{family.capitalize()}.** On the validation contexts, against "
                  f"{LABELS[retrieval]}: "
                  + "; ".join(f"{LABELS[v]}: {verdict(v, retrieval, 'validation')}"
                              for v in variants)
                  + f". Chosen: **{LABELS[chosen]}**"
                  + ("" if np.isfinite(on_validation[chosen]) else " (no validation cells: "
                     "the first variant)") + ". On the test contexts:", ""]
        lines += [f"- vs {LABELS[rival]}: {verdict(chosen, rival, 'test')}" for rival in rivals]
        lines.append("")
    spread = {m: [float(r["spread"]) for r in rows if r["method"] == m and r["split"] == "test"
                  and r["phase"] == "fresh" and r.get("spread") not in (None, "")]
              for m in HELD_OUT_FAMILIES["choosing among 8"][0]
              + HELD_OUT_FAMILIES["choosing among 8"][1]}
    spread = {m: np.mean(v) for m, v in spread.items() if v}
    if spread:
        lines += ["**How different the candidates are** (what choosing among 8 can find): on "
                  "the test contexts, each method's candidates differ pairwise in a mean of "
                  + ", ".join(f"{v:.1f} ({LABELS[m]})" for m, v in spread.items())
                  + " of the 48 parameters' levels.", ""]
    fresh = len({r["seed"] for r in rows if r["phase"] == "fresh"})
    test_cells = len({(r["robot"], r["height"]) for r in rows if r["split"] == "test"})
    lines += [resolution(fresh, test_cells) + " (Holm runs over the test cells alone.)",
              "", f"{LABELS['graphical_model_modes']}: the training examples' gaits, snapped "
              "to the grid, ranked by the retrained model's log-likelihood for the held-out "
              "context (`dcgait.search.rank_gaits`, a latent gait mode whose beams are whole "
              "gaits); " + LABELS["graphical_model_gaits"] + ": the same ranking, each "
              "candidate the library's gait itself, off the grid (what the grid's snapping "
              "costs a gait is in the Figs. 5-6 columns GA and GA on the grid); "
              + LABELS["graphical_model_refined"] + ": each of those gaits with every parameter "
              "moved to the neighbouring level (one either side) that the retrained model scores "
              "higher for the held-out context, its own value kept where none does "
              "(`dcgait.search.refine_gaits`).", "",
              "Every rollout: `held_out_rollouts.csv`; every test: `held_out_tests.csv`.", ""]
    return lines
