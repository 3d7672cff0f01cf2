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
import json
from pathlib import Path

import hydra
import torch
from _cli import evaluator, exit_on_user_error, expanded_model, sim_config, terrain
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf
from tqdm import tqdm

from dcgait.beyond import (
    ADAPT_METHODS,
    ADAPT_REFERENCES,
    Beyond,
    BeyondConfig,
    plot_cells,
)
from dcgait.beyond import report as beyond_report
from dcgait.experiments import (
    LABELS,
    Experiment,
    ExperimentConfig,
    anova,
    filmstrip,
    median_of,
    plot_efficiency,
    plot_figure,
    plot_limit_cycles,
    rollouts_to_reach,
    summarize,
)
from dcgait.factor_graph import EXPANDED_MODEL, load_checkpoint
from dcgait.library import BehaviorLibrary, atomic_write_text, load_libraries
from dcgait.provenance import provenance
from dcgait.robot import Morphology

STAGES = ("paper", "beyond")


def write_csv(path: Path, rows: list[dict]) -> None:
    tmp = path.with_suffix(".tmp")
    with tmp.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    tmp.replace(path)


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
    library = BehaviorLibrary.load(cfg.library_file)
    model, discretization, model_provenance = load_checkpoint(cfg.checkpoint)
    sim = sim_config(cfg)
    base_terrain = terrain(cfg).to_dict()
    record = provenance(OmegaConf.to_container(cfg, resolve=True), config.seed,
                        library=str(cfg.library_file),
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
            exp = Experiment(library, model, model.spec, discretization, ev, config,
                             base_terrain, Path(cfg.cache),
                             OmegaConf.to_container(cfg.train, resolve=True))
            sections += paper_stage(exp, config, library, sim, out)
        if "beyond" in stages:
            beyond = Beyond({"gm_paper": (model, discretization),
                             "gm_expanded": (expanded_graph, expanded_discretization)},
                            library, expanded, ev, beyond_config, base_terrain)
            sections += beyond_stage(beyond, beyond_config, out)

    report = "\n".join(["# Reproduction of the paper's experiments, and beyond", "",
                        *sections]) + "\n"
    atomic_write_text(out / "report.md", report)
    print(report)
    print(f"wrote {out}")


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
    summary = summarize(rows, config.bootstrap_resamples)
    for k, robot in enumerate(config.robots):
        plot_figure(summary, robot, out / f"fig{5 + k}_{robot}.png")
        if len(config.heights) > 1:
            (out / f"anova_{robot}.txt").write_text(anova(rows, robot).to_string() + "\n")

    traces, targets, efficiency_rows = {}, {}, []
    for robot in config.robots:
        for height in tqdm(config.efficiency_heights, desc=f"sample efficiency {robot}"):
            key = (robot, height)
            traces[key] = exp.efficiency(robot, height)
            targets[key] = median_of(rows, robot=robot, height=height, method="ga")
            for method, trace in traces[key].items():
                need = rollouts_to_reach(trace, 0.9 * targets[key], config.efficiency_rollouts)
                efficiency_rows.append({"robot": robot, "height": height, "method": method,
                                        "best": trace[-1], "ga_reward": targets[key],
                                        "rollouts_to_90pct": need})
    write_csv(out / "efficiency.csv", efficiency_rows)
    plot_efficiency(traces, targets, config.efficiency_rollouts, out / "efficiency.png")

    generalization = []
    if config.generalization:
        names = sorted({ex.morphology.name for ex in library})
        for name in tqdm(names, desc="leave one morphology out"):
            generalization += exp.leave_one_morphology_out(name)
        if generalization:
            write_csv(out / "generalization.csv", generalization)

    robot = Morphology.preset(config.robots[0])
    height = config.filmstrip_height
    gaits = {LABELS[m]: exp.candidates(m, robot, height, torch.Generator().manual_seed(0))[0]
             for m in ("ga", "ga_flat", "graphical_model")}
    filmstrip(robot, exp.world(height), gaits, out / "filmstrip.png", sim)
    plot_limit_cycles(gaits[LABELS["graphical_model"]], out / "limit_cycles.png",
                      sim.make_cpg(), sim.duration, sim.control_hz, sim.cpg_substeps)
    return render_report(config, rows, summary, efficiency_rows, generalization)


def beyond_stage(beyond: Beyond, config: BeyondConfig, out: Path) -> list[str]:
    """Unseen robots and failed joints (dcgait.beyond)."""
    with tqdm(total=len(beyond.cells()), desc="beyond cells") as bar:
        rows, efficiency_rows, traces, targets = beyond.run(bar)
    write_csv(out / "beyond_rollouts.csv", rows)
    write_csv(out / "beyond_efficiency.csv", efficiency_rows)
    summary = summarize(rows, config.bootstrap_resamples)
    figures = []
    for case in ("unseen", "damaged"):
        if any(r["case"] == case for r in rows):
            figures.append(plot_cells(summary, rows, case, out / f"beyond_{case}.png"))
            if config.adapt:
                figures.append(plot_cells(summary, rows, case, out / f"beyond_{case}_adapt.png",
                                          ADAPT_REFERENCES[case] + ADAPT_METHODS[case]))
    figures.append(plot_efficiency(traces, targets, config.efficiency_rollouts,
                                   out / "beyond_efficiency.png"))
    return beyond_report(config, rows, summary, efficiency_rows) + [
        "Figures: " + ", ".join(f"`{Path(f).name}`" for f in figures) + "; every rollout in "
        "`beyond_rollouts.csv`.", ""]


def render_report(config, rows, summary, efficiency_rows, generalization) -> list[str]:
    lines = ["## Figs. 5-6: median reward of the kept candidate (95 % bootstrap CI)", ""]
    for robot in config.robots:
        lines += [f"### {robot}", "", "| height (m) | " + " | ".join(
            LABELS[m] for m in config.methods()) + " |", "|---" * (len(config.methods()) + 1)
            + "|"]
        for height in config.heights:
            cells = {s["method"]: s for s in summary if s["robot"] == robot
                     and s["height"] == height}
            lines.append(f"| {height:.3f} | " + " | ".join(
                f"{cells[m]['median']:.3f} [{cells[m]['ci_low']:.3f}, {cells[m]['ci_high']:.3f}]"
                for m in config.methods()) + " |")
        lines.append("")

    def compare(robot, better, worse):
        wins = [h for h in config.heights if median_of(rows, robot=robot, height=h,
                method=better) > median_of(rows, robot=robot, height=h, method=worse)]
        return wins

    def shortfalls(robot, wins, better="graphical_model", worse="random"):
        """The heights where ``better`` does not beat ``worse``, with both medians."""
        def med(height, method):
            return median_of(rows, robot=robot, height=height, method=method)

        return "".join(f"; not at {h:.3f} m ({med(h, better):.3f} vs "
                       f"{med(h, worse):.3f})" for h in config.heights if h not in wins)

    lines += ["## The paper's claims beside this run", ""]
    for robot in config.robots:
        gm_wins = compare(robot, "graphical_model", "random")
        ga_wins = compare(robot, "ga", "graphical_model")
        high = [h for h in config.heights if h >= 0.03]
        flat_wins = [h for h in high if median_of(rows, robot=robot, height=h, method="ga")
                     > median_of(rows, robot=robot, height=h, method="ga_flat")]
        lines += [
            f"- **{robot}: graphical model beats random** (paper: only at low heights on the "
            f"normal robot). Here: at {len(gm_wins)} of {len(config.heights)} heights "
            f"({', '.join(f'{h:.3f}' for h in gm_wins) or 'none'}){shortfalls(robot, gm_wins)}.",
            f"- **{robot}: GA outperforms the graphical model** (paper: yes). Here: at "
            f"{len(ga_wins)} of {len(config.heights)} heights.",
            f"- **{robot}: GA trained with obstacles beats the flat-ground GA at higher "
            f"obstacles** (paper: yes). Here: at {len(flat_wins)} of {len(high)} heights "
            f">= 0.03 m.",
        ]
        for worse in ("random", "random_screened") if config.screen else ():
            wins = compare(robot, "graphical_model_screened", worse)
            lines.append(
                f"- **{robot}: {LABELS['graphical_model_screened']} beats {LABELS[worse]}** "
                f"(beyond the paper; budget below). Here: at {len(wins)} of "
                f"{len(config.heights)} heights"
                f"{shortfalls(robot, wins, 'graphical_model_screened', worse)}.")
    if config.screen:
        c = config.screen
        lines += ["", f"Screened: {c['candidates']} proposals (the {config.candidates} beams, "
                  f"then draws from the model's distributions; uniform draws for random) on "
                  f"{c['screen_rollouts']} rollout(s) each (seeds from {config.seed + 100}), the "
                  f"{c['keep']} best also on the {config.rollouts} rollouts above: "
                  f"{c['candidates'] * c['screen_rollouts'] + c['keep'] * config.rollouts} "
                  f"rollouts, the other methods {config.candidates * config.rollouts}."]
    lines += ["", "ANOVA (reward ~ method x height, type II) per robot: see `anova_<robot>.txt`;"
              " the paper reports both factors and their interaction significant (p < 0.01).",
              "", "## Sample efficiency (rollouts to reach 90 % of the GA-in-environment reward)",
              "", "| robot | height | method | best reached | GA reward | rollouts to 90 % |",
              "|---|---|---|---|---|---|"]
    for r in efficiency_rows:
        need = r["rollouts_to_90pct"] if r["rollouts_to_90pct"] is not None else "not reached"
        lines.append(f"| {r['robot']} | {r['height']:.3f} | {r['method']} | {r['best']:.3f} | "
                     f"{r['ga_reward']:.3f} | {need} |")
    if generalization:
        lines += ["", "## Generalization: leave one morphology out (median reward of the kept "
                  "candidate)", "", "| held-out robot | height | graphical model | random |",
                  "|---|---|---|---|"]
        cells = {(g["robot"], g["height"], g["method"]): g["median_reward"] for g in
                 generalization}
        for robot, height in sorted({(g["robot"], g["height"]) for g in generalization}):
            gm, rand = (cells[(robot, height, m)] for m in ("graphical_model", "random"))
            lines.append(f"| {robot} | {height:.3f} | {gm:.3f} | {rand:.3f} |")
    lines += ["", "Figures: `fig5_normal.png`, `fig6_tall.png`, `efficiency.png`, "
              "`filmstrip.png`, `limit_cycles.png`.", ""]
    return lines


if __name__ == "__main__":
    main()
