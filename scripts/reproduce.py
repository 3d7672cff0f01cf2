"""Reproduce the paper's experiments (Figs. 5-6) and go beyond them, with one command.

    python scripts/reproduce.py                      # the paper's protocol, then beyond it
    python scripts/reproduce.py stages=[beyond]      # only unseen robots and failed joints
    python scripts/reproduce.py experiment=quick beyond=quick   # a smoke run of both

Writes into the Hydra run directory: ``rollouts.csv`` (every rollout), ``fig5_normal.png`` /
``fig6_tall.png``, ``anova_<robot>.txt``, ``efficiency.png`` and ``efficiency.csv``,
``generalization.csv``, ``filmstrip.png``, ``limit_cycles.png``; for the ``beyond`` stage
(:mod:`dcgait.beyond`) ``beyond_rollouts.csv``, ``beyond_efficiency.csv``,
``beyond_unseen.png``, ``beyond_damaged.png``, ``beyond_efficiency.png``; and
``provenance.json`` and ``report.md``, which sets each of the paper's claims beside what was
measured.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import logging
from pathlib import Path

import hydra
import numpy as np
import torch
from _cli import evaluator, exit_on_user_error, sim_config, terrain
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf
from tqdm import tqdm

from dcgait._io import atomic_write_text
from dcgait.beyond import (
    ADAPT_METHODS,
    ADAPT_REFERENCES,
    Beyond,
    BeyondConfig,
    comparisons,
    plot_cells,
)
from dcgait.beyond import report as beyond_report
from dcgait.experiments import (
    BASELINES,
    EFFICIENCY_POINTS,
    LABELS,
    SCREENED_METHODS,
    Experiment,
    ExperimentConfig,
    anova,
    filmstrip,
    median_of,
    paired_tests,
    plot_efficiency,
    plot_figure,
    plot_limit_cycles,
    resolution,
    rollouts_to_reach,
    summarize,
)
from dcgait.factor_graph import context_key, load_checkpoint, split_contexts
from dcgait.library import BehaviorLibrary, load_libraries
from dcgait.provenance import file_sha256, provenance
from dcgait.registry import EXPANDED_MODEL, expanded_model
from dcgait.robot import Morphology

STAGES = ("paper", "beyond")
GENERALIZATION_RIVALS = ("random", "retrieval", "context_free")
log = logging.getLogger("dcgait.reproduce")


def write_csv(path: Path, rows: list[dict]) -> None:
    text = io.StringIO(newline="")
    writer = csv.DictWriter(text, fieldnames=list(rows[0]))
    writer.writeheader()
    writer.writerows(rows)
    atomic_write_text(path, text.getvalue())


@hydra.main(config_path="../conf", config_name="reproduce", version_base=None)
@exit_on_user_error
def main(cfg: DictConfig) -> None:
    out = Path(HydraConfig.get().runtime.output_dir)
    stages = list(cfg.stages)
    unknown = set(stages) - set(STAGES)
    if unknown or not stages:
        raise ValueError(f"stages={stages}: choose from {list(STAGES)}")
    config = ExperimentConfig(**_tuples(cfg.experiment))
    beyond_config = BeyondConfig(**_tuples(cfg.beyond))
    library = BehaviorLibrary.load(cfg.library.path)
    model, discretization, model_provenance = load_checkpoint(cfg.checkpoint)
    sim = sim_config(cfg)
    base_terrain = terrain(cfg).to_dict()
    record = provenance(OmegaConf.to_container(cfg, resolve=True), config.seed,
                        library=str(cfg.library.path),
                        library_git_revision=library.provenance.get("git_revision"),
                        checkpoint=str(cfg.checkpoint),
                        model_git_revision=model_provenance.get("git_revision"))
    if "beyond" in stages:
        expanded = load_libraries(list(cfg.expanded_library_files))
        expanded_path = cfg.expanded_checkpoint or expanded_model(EXPANDED_MODEL)
        expanded_graph, expanded_discretization, expanded_provenance = load_checkpoint(
            expanded_path)
        record |= {"expanded_libraries": [str(p) for p in cfg.expanded_library_files],
                   "expanded_checkpoint": str(expanded_path),
                   "expanded_model_git_revision": expanded_provenance.get("git_revision")}
    atomic_write_text(out / "provenance.json", json.dumps(record, indent=1) + "\n")

    sections = [f"Code git {record['git_revision']}; library git "
                f"{record['library_git_revision']}; model git {record['model_git_revision']}; "
                f"{record['date']}. Every number below is measured by this run; nothing is "
                f"tuned by hand.", ""]
    with evaluator(cfg, sim) as ev:
        if "paper" in stages:
            # GA gaits learned for heights the library lacks belong to that library
            cache = Path(cfg.cache)
            cache = cache.with_name(f"{cache.stem}_{file_sha256(cfg.library.path)[:12]}"
                                    f"{cache.suffix}")
            exp = Experiment(library, model, model.spec, discretization, ev, config,
                             base_terrain, cache,
                             OmegaConf.to_container(cfg.train, resolve=True))
            sections += paper_stage(exp, config, library, sim, out)
        if "beyond" in stages:
            beyond = Beyond({"gm_paper": (model, discretization),
                             "gm_expanded": (expanded_graph, expanded_discretization)},
                            library, expanded, ev, beyond_config, base_terrain)
            # the cells depend on these settings and the bytes of these files, not their paths
            key = hashlib.sha256(json.dumps(
                {"config": {k: record["config"][k] for k in ("beyond", "sim", "cpg",
                                                             "terrain")},
                 "data": [file_sha256(p) for p in (cfg.library.path, cfg.checkpoint,
                                                   *cfg.expanded_library_files,
                                                   expanded_path)]},
                sort_keys=True, default=str).encode()).hexdigest()
            sections += beyond_stage(beyond, beyond_config, out,
                                     Path(cfg.cache).with_name("beyond_cells.json"), key)

    report = "\n".join(["# Reproduction of the paper's experiments, and beyond", "",
                        *sections]) + "\n"
    atomic_write_text(out / "report.md", report)
    for line in report.splitlines():  # the claims; the tables are in the report
        if line.startswith(("**", "- vs ", "- **unseen", "With ")):
            log.info(line)
    log.info(f"wrote {out / 'report.md'} and its figures and tables")


def _tuples(node) -> dict:
    return {k: tuple(v) if isinstance(v, list) else v
            for k, v in OmegaConf.to_container(node, resolve=True).items()}


def paper_stage(exp: Experiment, config: ExperimentConfig, library: BehaviorLibrary, sim,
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
                              anova(rows, robot, phase="fresh").to_string() + "\n")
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
        validation, test = split_contexts(library, seed=config.split_seed)
        split = {(e.morphology.name, e.obstacle_height): "validation"
                 if context_key(e) in validation else "test" for e in library}
        for r in held_rows:
            r["split"] = split[(r["robot"], r["height"])]
        write_csv(out / "held_out_rollouts.csv", held_rows)
        held_tests = held_out_tests(held_rows)
        write_csv(out / "held_out_tests.csv", held_tests)

    traces, fresh, targets, efficiency_rows = {}, {}, {}, []
    per = config.efficiency_rollouts
    for robot in config.robots:
        for height in tqdm(config.efficiency_heights, desc=f"sample efficiency {robot}"):
            key = (robot, height)
            traces[key], fresh[key] = exp.efficiency(robot, height)
            targets[key] = median_of(rows, "fresh", robot=robot, height=height, method="ga")
            for method, trace in traces[key].items():
                reached = [c * per for c, m in fresh[key][method] if m >= 0.9 * targets[key]]
                efficiency_rows.append({
                    "robot": robot, "height": height, "method": method, "best": trace[-1],
                    "fresh_best": fresh[key][method][-1][1], "ga_reward": targets[key],
                    "rollouts_to_90pct": rollouts_to_reach(trace, 0.9 * targets[key], per),
                    "fresh_rollouts_to_90pct": reached[0] if reached else None})
    write_csv(out / "efficiency.csv", efficiency_rows)
    write_csv(out / "efficiency_fresh.csv", [
        {"robot": k[0], "height": k[1], "method": m, "candidates": c, "rollouts": c * per,
         "fresh_median": v} for k, methods in fresh.items() for m, pts in methods.items()
        for c, v in pts])
    plot_efficiency(traces, {k: 0.9 * v for k, v in targets.items()}, per,
                    out / "efficiency.png", fresh, "90 % of the GA gait's fresh median")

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
    return (render_report(config, rows, summary, tests, efficiency_rows, generalization,
                          generalization_tests) + held_out_report(held_rows, held_tests))


def beyond_stage(beyond: Beyond, config: BeyondConfig, out: Path, checkpoint: Path,
                 key: str) -> list[str]:
    """Unseen robots and failed joints (dcgait.beyond); finished cells are kept in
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
            if config.adapt:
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


def render_report(config, rows, summary, tests, efficiency_rows, generalization,
                  generalization_tests) -> list[str]:
    methods = config.methods()
    lines = ["## Figs. 5-6: median reward of the kept candidate on fresh rollouts (95 % "
             "bootstrap CI)", "",
             f"Each method chooses its gait on the protocol's {config.rollouts} rollouts (seeds "
             f"from {config.seed}); the figures are that gait's "
             f"{config.fresh_rollouts or config.rollouts} rollouts on seeds no choice saw (from "
             f"{config.seed + 200}).", ""]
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

    lines += ["## What the graphical model adds: paired tests on the fresh rollouts", "",
              "Per cell, the model's kept gait against each rival's on the same seeds "
              "(Wilcoxon signed-rank, two-sided; Holm-corrected across the cells of each "
              "comparison). A win or a loss counts only at Holm p < 0.05.", "",
              "| model | rival | cells | significant wins | significant losses | "
              "median difference > 0 |", "|---|---|---|---|---|---|"]
    pairs = list(dict.fromkeys((t["method"], t["baseline"]) for t in tests))
    for method, rival in pairs:
        cells = [t for t in tests if (t["method"], t["baseline"]) == (method, rival)]
        lines.append(f"| {LABELS[method]} | {LABELS[rival]} | {len(cells)} | "
                     f"{sum(t['win'] for t in cells)} | {sum(t['loss'] for t in cells)} | "
                     f"{sum(t['median_difference'] > 0 for t in cells)} |")
    lines += ["", "Every cell's difference and p-values: `paired_tests.csv`.", "",
              resolution(config.fresh_rollouts or config.rollouts,
                         len(config.robots) * len(config.heights)), ""]

    def compare(robot, better, worse):
        return [h for h in config.heights
                if median_of(rows, "fresh", robot=robot, height=h, method=better)
                > median_of(rows, "fresh", robot=robot, height=h, method=worse)]

    lines += ["## The paper's claims beside this run (fresh rollouts)", ""]
    for robot in config.robots:
        significant = {(t["baseline"], t["height"]) for t in tests
                       if t["robot"] == robot and t["method"] == "graphical_model" and t["win"]}
        gm_wins = compare(robot, "graphical_model", "random")
        ga_wins = compare(robot, "ga", "graphical_model")
        high = [h for h in config.heights if h >= 0.03]
        flat_wins = [h for h in high if h in compare(robot, "ga", "ga_flat")]
        lines += [
            f"- **{robot}: graphical model beats random** (paper: only at low heights on the "
            f"normal robot). Here: higher median at {len(gm_wins)} of {len(config.heights)} "
            f"heights, significantly at "
            f"{sum(1 for b, _ in significant if b == 'random')}.",
            f"- **{robot}: GA outperforms the graphical model** (paper: yes). Here: at "
            f"{len(ga_wins)} of {len(config.heights)} heights.",
            f"- **{robot}: GA trained with obstacles beats the flat-ground GA at higher "
            f"obstacles** (paper: yes). Here: at {len(flat_wins)} of {len(high)} heights "
            f">= 0.03 m.",
        ]
    if config.screen:
        c = config.screen
        lines += ["", f"{LABELS[SCREENED_METHODS[0]]}: {c['candidates']} proposals (the "
                  f"{config.candidates} beams, then draws from the model's distributions; "
                  f"uniform draws for random) on {c['screen_rollouts']} rollout(s) each (seeds "
                  f"from {config.seed + 100}), the {c['keep']} best also on the "
                  f"{config.rollouts} protocol rollouts: "
                  f"{c['candidates'] * c['screen_rollouts'] + c['keep'] * config.rollouts} "
                  f"rollouts, the paper's methods {config.candidates * config.rollouts}."]
    if config.baselines:
        lines += ["", "Baselines: retrieval = the library gaits of the "
                  f"{config.candidates} nearest contexts (Hamming distance over the model's "
                  "own boolean context features; ties by height, then reward); context-free ="
                  f" the {config.candidates} most likely joint levels under each parameter's "
                  "level frequencies in the library; GA on the grid = the GA gait snapped to "
                  "the 21 levels (what any model on this grid can at best propose)."]
    lines += ["", "ANOVA (reward ~ method x height, type II, fresh rollouts) per robot over the "
              "paper's four methods: `anova_<robot>.txt`; the paper reports both factors and "
              "their interaction significant (p < 0.01). Over the graphical model and random "
              "alone: `anova_gm_random_<robot>.txt`.",
              "", "## Sample efficiency (rollouts to reach 90 % of the GA-in-environment reward)",
              "", "Every method's best candidate so far is judged on the "
              f"{config.efficiency_rollouts} rollouts that "
              "chose it (optimistic: the best of many on few rollouts) and, at "
              f"{', '.join(str(c) for c in EFFICIENCY_POINTS)} candidates and the whole budget,"
              " re-rolled on the fresh seeds (`efficiency_fresh.csv`, the dots in "
              "`efficiency.png`); the GA reward is the library gait's fresh median.", "",
              "| robot | height | method | best (choosing rollouts) | best, fresh | GA reward | "
              "rollouts to 90 % (choosing) | rollouts to 90 % (fresh) |",
              "|---|---|---|---|---|---|---|---|"]
    for r in efficiency_rows:
        need, fresh_need = (r[k] if r[k] is not None else "not reached"
                            for k in ("rollouts_to_90pct", "fresh_rollouts_to_90pct"))
        lines.append(f"| {r['robot']} | {r['height']:.3f} | {r['method']} | {r['best']:.3f} | "
                     f"{r['fresh_best']:.3f} | {r['ga_reward']:.3f} | {need} | {fresh_need} |")
    if generalization:
        p = {(t["robot"], t["height"], t["baseline"]): t for t in generalization_tests}
        lines += ["", "## Generalization: leave one morphology out", "",
                  "The model retrained without any example of the robot; its beams, random "
                  "sampling, retrieval and the context-free model (both from the rest of the "
                  "library) each chosen on the protocol's rollouts; medians of the kept gait on "
                  "fresh rollouts, p: the model against that rival (Wilcoxon by seed, Holm "
                  "across cells).", "",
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
                         f"in {sum(t['loss'] for t in mine)}, higher median in "
                         f"{sum(t['median_difference'] > 0 for t in mine)}.")
    figures = [f"fig{5 + k}_{robot}.png" for k, robot in enumerate(config.robots)]
    lines += ["", "Figures: " + ", ".join(f"`{f}`" for f in figures + [
        "efficiency.png", "filmstrip.png", "limit_cycles.png"]) + ".", ""]
    return lines


#: per proposer family of the leave-one-context-out study: the model's variants, the rivals
HELD_OUT_FAMILIES = {
    "choosing among 8": (("graphical_model", "graphical_model_modes"),
                         ("retrieval", "context_free", "random", "ga")),
    "one query, no rollouts": (("graphical_model_first", "graphical_model_modes_first"),
                               ("retrieval_first", "context_free_first", "ga")),
}


def held_out_tests(rows: list[dict]) -> list[dict]:
    """Every model variant against its family's rivals, Holm across the cells of each split
    (validation, test) separately; each test dict gets its ``split``."""
    tests = []
    for split in ("validation", "test"):
        mine = [r for r in rows if r["split"] == split]
        for variants, rivals in HELD_OUT_FAMILIES.values():
            for variant in variants:
                tests += [t | {"split": split} for t in paired_tests(mine, variant, rivals)]
    return tests


def held_out_report(rows: list[dict], tests: list[dict]) -> list[str]:
    """Leave one context out: the model variant chosen on the validation contexts against
    the library's own answers on the test contexts, cell by cell."""
    if not rows:
        return []
    shown = ("ga", "graphical_model", "graphical_model_modes", "retrieval", "context_free",
             "random", "graphical_model_first", "graphical_model_modes_first",
             "retrieval_first")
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
                f"losses in {sum(t['loss'] for t in mine)}, higher median in "
                f"{sum(t['median_difference'] > 0 for t in mine)} (mean paired median "
                f"difference {np.mean([t['median_difference'] for t in mine]):+.3f})")

    for family, (variants, rivals) in HELD_OUT_FAMILIES.items():
        retrieval = rivals[0]

        on_validation = {v: float(np.mean([t["median_difference"] for t in tests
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
    fresh = len({r["seed"] for r in rows if r["phase"] == "fresh"})
    test_cells = len({(r["robot"], r["height"]) for r in rows if r["split"] == "test"})
    lines += [resolution(fresh, test_cells) + " (Holm runs over the test cells alone.)",
              "", f"{LABELS['graphical_model_modes']}: the training examples' gaits, snapped "
              "to the grid, ranked by the retrained model's log-likelihood for the held-out "
              "context (`dcgait.search.rank_gaits`, a latent gait mode whose beams are whole "
              "gaits).", "",
              "Every rollout: `held_out_rollouts.csv`; every test: `held_out_tests.csv`.", ""]
    return lines

if __name__ == "__main__":
    main()
