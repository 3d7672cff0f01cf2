"""The studies' runs: each writes its rollouts, tests, figures and report section into a
folder, so that a job only loads the data and composes them (``dcgait reproduce``).

* :func:`run_paper`: Figs. 5-6, ANOVA, sample efficiency, leave one context and one
  morphology out, the pictures (:class:`~dcgait.studies.paper.PaperStudy`);
* :func:`run_ceiling`: every library gait on every held-out context, and the transfer ranker
  (:class:`~dcgait.studies.ceiling.LibraryCeiling`);
* :func:`run_beyond`: unseen robots and failed joints
  (:class:`~dcgait.studies.beyond.BeyondStudy`).

Each returns its section of the job's report as markdown lines.
"""

from __future__ import annotations

import logging
from pathlib import Path

import torch
from tqdm import tqdm

from .._io import atomic_write_csv as write_csv
from .._io import atomic_write_text
from ..baselines import context_key, split_contexts
from ..library import BehaviorLibrary
from ..pictures import filmstrip, plot_limit_cycles
from ..robot import Morphology
from .beyond import ADAPT_METHODS, ADAPT_REFERENCES, BeyondConfig, BeyondStudy, comparisons
from .beyond_report import report as beyond_report
from .ceiling import (
    TRANSFER_KINDS,
    LibraryCeiling,
    ceiling_choices,
    ceiling_tests,
    choose_transfer,
    transfer_choices,
    transfer_tests,
)
from .efficiency import rollouts_to_reach
from .held_out import held_out_tests
from .paper import BASELINES, GENERALIZATION_RIVALS, LABELS, METHODS, ExperimentConfig, PaperStudy
from .plots import plot_cells, plot_efficiency, plot_figure
from .reports import held_out_report, transfer_report
from .reports import report as paper_report
from .stats import anova, median_of, paired_tests, summarize

__all__ = ["EFFECTS", "context_splits", "run_beyond", "run_ceiling", "run_paper"]

#: where each report's effects section goes: filled from the run's rollouts at the end
#: (:func:`dcgait.studies.claims.refresh`), as ``scripts/results_tables.py --write`` does
EFFECTS = ["<!-- claims:effects -->", "<!-- /claims:effects -->", ""]
log = logging.getLogger("dcgait.reproduce")


def context_splits(library: BehaviorLibrary, config: ExperimentConfig) -> dict[tuple, str]:
    """(robot, height) of every library context to "validation" or "test"."""
    validation, _ = split_contexts(library, seed=config.split_seed)
    return {(e.morphology.name, e.obstacle_height): "validation"
            if context_key(e) in validation else "test" for e in library}


def run_ceiling(exp: PaperStudy, config: ExperimentConfig, library: BehaviorLibrary,
                  out: Path, header: list[str]) -> list[str]:
    """Every library gait on every held-out context: what choosing among them can reach, and
    the transfer ranker chosen on the validation contexts."""
    keys = exp.held_out_contexts()
    if not keys:
        return []
    out.mkdir(exist_ok=True)
    study = LibraryCeiling(exp)
    cross, cross_rows = study.cross_evaluation()
    write_csv(out / "transfer_rollouts.csv", cross_rows)
    rows = []
    for key in tqdm(keys, desc="library ceiling"):
        rows += study.library_ceiling(key)
    split = context_splits(library, config)
    write_csv(out / "ceiling_rollouts.csv", [r | {"split": split[(r["robot"], r["height"])]}
                                            for r in rows])
    kept = ceiling_choices(rows)
    tests = ceiling_tests(kept)
    write_csv(out / "ceiling_tests.csv", tests)
    # the ceiling's section is generated from ceiling_rollouts.csv (dcgait.studies.claims)
    lines = ["<!-- claims:ceiling -->", "<!-- /claims:ceiling -->", ""]

    designs = study.transfer_designs()
    rankings = {d: {} for d in designs}
    for key in keys:
        held = next(ex for ex in library if context_key(ex) == key)
        orders = {(h, s): study.transfer_ranking(cross, key, h, s) for h, s, _ in designs}
        for h, s, k in designs:
            rankings[(h, s, k)][(held.morphology.name, held.obstacle_height)] = orders[(h, s)]
    kept += transfer_choices(rows, rankings)
    chosen, gaps = choose_transfer(kept, designs, split)
    judged = {}
    for kind in TRANSFER_KINDS:
        judged[kind] = []
        for cell in tqdm(study.transfer_cells(kind), desc=f"transfer, held-out {kind}s"):
            judged[kind] += study.transfer_cell(cross, chosen, *cell)
        write_csv(out / f"transfer_held_out_{kind}s.csv", judged[kind])
    tests = transfer_tests(judged, split)
    write_csv(out / "transfer_tests.csv", tests)
    lines += transfer_report(kept, split, chosen, gaps, judged, tests)
    atomic_write_text(out / "report.md", "\n".join(["# The library's ceiling", "", *header,
                                                   *lines, *EFFECTS]) + "\n")
    return ["## What choosing among the library's own gaits can reach", "",
            "Cell by cell, and the headroom cross-fitted: `library_ceiling/report.md`.", ""] + [
        line for line in lines if line.startswith("- **")] + [""]


def run_paper(exp: PaperStudy, config: ExperimentConfig, library: BehaviorLibrary, sim,
                out: Path) -> list[str]:
    """Figs. 5-6, ANOVA, sample efficiency, leave-one-morphology-out and the pictures."""
    rows = []
    with tqdm(total=len(config.robots) * len(config.heights) * len(config.methods()),
              desc="Figs. 5-6 cells") as bar:
        for robot in config.robots:
            rows += exp.figure(robot, bar)
    write_csv(out / "rollouts.csv", rows)
    summary = summarize(rows, config.bootstrap_resamples, phase="fresh")
    for k, robot in enumerate(config.robots):
        plot_figure(summary, robot, out / f"fig{5 + k}_{robot}.png")
        if len(config.heights) > 1:
            atomic_write_text(out / f"anova_{robot}.txt",
                              anova(rows, robot, METHODS, phase="fresh").to_string() + "\n")
            atomic_write_text(out / f"anova_gm_random_{robot}.txt", anova(
                rows, robot, ("graphical_model", "random"), phase="fresh").to_string() + "\n")
    rivals = tuple(m for m in ("random", *BASELINES, "ga") if m in config.methods())
    tests = paired_tests(rows, "graphical_model", rivals)
    if config.screen:
        tests += paired_tests(rows, "graphical_model_screened",
                              tuple(m for m in ("random_screened", *rivals)))
    if tests:
        write_csv(out / "paired_tests.csv", tests)

    held_rows = []
    for key in tqdm(exp.held_out_contexts(), desc="leave one context out"):
        held_rows += exp.leave_one_context_out(key)
    held_tests = []
    if held_rows:
        split = context_splits(library, config)
        for r in held_rows:
            r["split"] = split[(r["robot"], r["height"])]
        write_csv(out / "held_out_rollouts.csv", held_rows)
        held_tests = held_out_tests(held_rows)
        write_csv(out / "held_out_tests.csv", held_tests)

    efficiency_rows = _efficiency(exp, config, rows, out)

    generalization, generalization_tests = [], []
    if config.generalization:
        names = sorted({ex.morphology.name for ex in library})
        for name in tqdm(names, desc="leave one morphology out"):
            generalization += exp.leave_one_morphology_out(name)
        if generalization:
            write_csv(out / "generalization.csv", generalization)
            generalization_tests = paired_tests(generalization, "graphical_model",
                                                GENERALIZATION_RIVALS)

    robot = Morphology.preset(config.robots[0])
    height = config.filmstrip_height
    gaits = {LABELS[m]: exp.candidates(m, robot, height, torch.Generator().manual_seed(0))[0]
             for m in ("ga", "ga_flat", "graphical_model")}
    filmstrip(robot, exp.world(height), gaits, out / "filmstrip.png", sim)
    plot_limit_cycles(gaits[LABELS["graphical_model"]], out / "limit_cycles.png",
                      sim.make_cpg(), sim.duration, sim.control_hz, sim.cpg_substeps)
    return (paper_report(config, rows, summary, tests, efficiency_rows, generalization,
                         generalization_tests) + held_out_report(held_rows, held_tests))


def _efficiency(exp: PaperStudy, config: ExperimentConfig, rows: list[dict],
                     out: Path) -> list[dict]:
    """Sample efficiency (rollouts to 90 % of the GA gait's fresh median in ``rows``), its
    tables and figure; the rows of ``efficiency.csv``."""
    traces, fresh, targets, efficiency_rows = {}, {}, {}, []
    per = config.efficiency_rollouts
    for robot in config.robots:
        for height in tqdm(config.efficiency_heights, desc=f"sample efficiency {robot}"):
            key = (robot, height)
            traces[key], fresh[key] = exp.efficiency(robot, height)
            targets[key] = median_of(rows, "fresh", robot=robot, height=height, method="ga")
            snapped = (median_of(rows, "fresh", robot=robot, height=height, method="ga_snapped")
                       if config.baselines else None)
            for method, trace in traces[key].items():
                reached = [c * per for c, m in fresh[key][method] if m >= 0.9 * targets[key]]
                efficiency_rows.append({
                    "robot": robot, "height": height, "method": method, "best": trace[-1],
                    "fresh_best": fresh[key][method][-1][1], "ga_reward": targets[key],
                    "ga_snapped_reward": snapped,
                    "rollouts_to_90pct": rollouts_to_reach(trace, 0.9 * targets[key], per),
                    "fresh_rollouts_to_90pct": reached[0] if reached else None})
    if efficiency_rows:  # experiment.efficiency_heights=[] skips the study
        write_csv(out / "efficiency.csv", efficiency_rows)
        write_csv(out / "efficiency_fresh.csv", [
            {"robot": k[0], "height": k[1], "method": m, "candidates": c, "rollouts": c * per,
             "fresh_median": v} for k, methods in fresh.items() for m, pts in methods.items()
            for c, v in pts])
        plot_efficiency(traces, {k: 0.9 * v for k, v in targets.items()}, per,
                        out / "efficiency.png", fresh, "90 % of the GA gait's fresh median")
    return efficiency_rows


def run_beyond(beyond: BeyondStudy, config: BeyondConfig, out: Path, checkpoint: Path,
                 key: str) -> list[str]:
    """Unseen robots and failed joints (dcgait.studies.beyond); finished cells are kept in
    ``checkpoint`` (under ``key``), so a stopped run resumes."""
    with tqdm(total=len(beyond.cells()), desc="beyond cells") as bar:
        rows, efficiency_rows, traces, targets = beyond.run(bar, checkpoint, key)
    write_csv(out / "beyond_rollouts.csv", rows)
    write_csv(out / "beyond_efficiency.csv", efficiency_rows)
    tested = comparisons(config, rows)
    write_csv(out / "beyond_tests.csv", tested)
    summary = summarize(rows, config.bootstrap_resamples,
                        phase="fresh" if config.fresh_rollouts else "protocol")
    figures = []
    for case in ("unseen", "damaged"):
        if any(r["case"] == case for r in rows):
            figures.append(plot_cells(summary, rows, case, out / f"beyond_{case}.png"))
            if config.screen:
                figures.append(plot_cells(summary, rows, case, out / f"beyond_{case}_adapt.png",
                                          ADAPT_REFERENCES[case] + ADAPT_METHODS[case]))
    figures.append(plot_efficiency(traces, targets, config.efficiency_rollouts,
                                   out / "beyond_efficiency.png", target_label=(
                                       "target: 90 % of GA (unseen robot), the intact gait "
                                       "(failed joint)")))
    for case in ("unseen", "damaged"):
        mine = [t for t in tested if t["case"] == case and t["method"] == "gm_expanded"]
        for rival in dict.fromkeys(t["baseline"] for t in mine):
            cells = [t for t in mine if t["baseline"] == rival]
            log.info("beyond %s: gm_expanded vs %s: %d wins, %d losses of %d cells", case,
                     rival, sum(t["win"] for t in cells), sum(t["loss"] for t in cells),
                     len(cells))
    return beyond_report(config, rows, summary, efficiency_rows, tested) + [
        "Figures: " + ", ".join(f"`{Path(f).name}`" for f in figures) + "; every rollout in "
        "`beyond_rollouts.csv`, every test in `beyond_tests.csv`.", ""]
