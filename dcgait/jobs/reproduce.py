"""Reproduce the paper's experiments (Figs. 5-6) and go beyond them, with one command.

    dcgait reproduce                      # the paper's protocol, then beyond it
    dcgait reproduce stages=[heights]     # only the heights the library lacks
    dcgait reproduce stages=[beyond]      # only unseen robots and failed joints
    dcgait reproduce stages=[ceiling]     # what choosing library gaits can reach,
                                                     # and the transfer ranker
    dcgait reproduce experiment=quick beyond=quick   # a smoke run of all
    dcgait reproduce stages=[adapt]       # the adaptation study (dcgait adapt-study)
    dcgait reproduce stages=[adapt_transfer]  # on unseen robots (dcgait adapt-transfer)

Writes into the Hydra run directory: ``rollouts.csv`` (every rollout), ``fig5_normal.png`` /
``fig6_tall.png``, ``anova_<robot>.txt``, ``efficiency.png`` and ``efficiency.csv``,
``generalization.csv``, ``filmstrip.png``, ``limit_cycles.png``; for the ``heights`` stage
the same Figs. 5-6 files and a ``report.md`` in ``missing_heights/``; for the ``beyond`` stage
(:mod:`dcgait.studies.beyond`) ``beyond_rollouts.csv``, ``beyond_efficiency.csv``,
``beyond_unseen.png``, ``beyond_damaged.png``, ``beyond_efficiency.png``; for the ``ceiling``
stage ``ceiling_rollouts.csv``, ``ceiling_tests.csv``, the cross-evaluation
``transfer_rollouts.csv``, the transfer ranker's ``transfer_held_out_<kind>s.csv`` and
``transfer_tests.csv``, and a ``report.md`` in ``library_ceiling/``; for the ``adapt`` stage
the adaptation study's files in ``adapt/`` (:mod:`dcgait.studies.adapt`), for
``adapt_transfer`` those of the study on unseen robots in ``adapt_transfer/``; and
``provenance.json`` and ``report.md``, which sets each of the paper's claims beside what was
measured.
"""

from __future__ import annotations

import hashlib
import json
import logging
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from dcgait._io import atomic_write_text
from dcgait.factor_graph import load_checkpoint
from dcgait.jobs._cli import evaluator, exit_on_user_error, sim_config, terrain
from dcgait.jobs.adapt_study import run_study as run_adapt_study
from dcgait.library import BehaviorLibrary, load_libraries
from dcgait.provenance import file_sha256, provenance
from dcgait.registry import EXPANDED_MODEL, compose, expanded_model
from dcgait.studies.beyond import BeyondConfig, BeyondStudy
from dcgait.studies.claims import refresh
from dcgait.studies.paper import ExperimentConfig, PaperStudy
from dcgait.studies.stages import EFFECTS, run_beyond, run_ceiling, run_paper

STAGES = ("paper", "heights", "beyond", "ceiling", "adapt", "adapt_transfer")
log = logging.getLogger("dcgait.reproduce")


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
    model, model_provenance = load_checkpoint(cfg.checkpoint)
    sim = sim_config(cfg)
    base_terrain = terrain(cfg)
    record = provenance(OmegaConf.to_container(cfg, resolve=True), config.seed,
                        library=str(cfg.library.path),
                        library_git_revision=library.provenance.get("git_revision"),
                        checkpoint=str(cfg.checkpoint),
                        model_git_revision=model_provenance.get("git_revision"))
    if "beyond" in stages:
        expanded = load_libraries(list(cfg.expanded_library_files))
        expanded_path = cfg.expanded_checkpoint or expanded_model(EXPANDED_MODEL)
        expanded_graph, expanded_provenance = load_checkpoint(expanded_path)
        record |= {"expanded_libraries": [str(p) for p in cfg.expanded_library_files],
                   "expanded_checkpoint": str(expanded_path),
                   "expanded_model_git_revision": expanded_provenance.get("git_revision")}
    atomic_write_text(out / "provenance.json", json.dumps(record, indent=1) + "\n")

    sections = [f"Code git {record['git_revision']}; library git "
                f"{record['library_git_revision']}; model git {record['model_git_revision']}; "
                f"{record['date']}. Every number below is measured by this run; nothing is "
                f"tuned by hand.", ""]
    # GA gaits learned for heights the library lacks belong to that library
    cache = Path(cfg.cache)
    cache = cache.with_name(f"{cache.stem}_{file_sha256(cfg.library.path)[:12]}{cache.suffix}")
    train_config = OmegaConf.to_container(cfg.train, resolve=True)
    with evaluator(cfg, sim) as ev:
        if "paper" in stages:
            exp = PaperStudy(library, model, ev, config, base_terrain, cache, train_config)
            sections += run_paper(exp, config, library, sim, out)
        if "heights" in stages:
            # a study of its own, in its own folder: the paper's protocol where the library
            # has no example, so that no method can simply return the library's gait
            lacking = config.at_lacking_heights()
            exp = PaperStudy(library, model, ev, lacking, base_terrain, cache, train_config)
            (out / "missing_heights").mkdir(exist_ok=True)
            lines = run_paper(exp, lacking, library, sim, out / "missing_heights")
            atomic_write_text(out / "missing_heights" / "report.md", "\n".join(
                ["# Heights the library lacks", "", *sections[:2], *lines, *EFFECTS]) + "\n")
            sections += ["## Heights the library lacks", "",
                         f"Figs. 5-6 at {', '.join(f'{h:g}' for h in lacking.heights)} m, every "
                         "baseline, paired tests: `missing_heights/report.md`.", ""]
        if "ceiling" in stages:
            exp = PaperStudy(library, model, ev, config, base_terrain, cache, train_config)
            sections += run_ceiling(exp, config, library, out / "library_ceiling",
                                      sections[:2])
        if "beyond" in stages:
            beyond = BeyondStudy({"gm_paper": model, "gm_expanded": expanded_graph}, library,
                            expanded, ev, beyond_config, base_terrain)
            # the cells depend on these settings and the bytes of these files, not their paths
            key = hashlib.sha256(json.dumps(
                {"config": {k: record["config"][k] for k in ("beyond", "sim", "cpg",
                                                             "terrain")},
                 "data": [file_sha256(p) for p in (cfg.library.path, cfg.checkpoint,
                                                   *cfg.expanded_library_files,
                                                   expanded_path)]},
                sort_keys=True, default=str).encode()).hexdigest()
            sections += run_beyond(beyond, beyond_config, out,
                                     Path(cfg.cache).with_name("beyond_cells.json"), key)

    for stage, title in (("adapt", "Adaptation to damage"),
                         ("adapt_transfer", "Adaptation to unseen robots")):
        if stage in stages:
            # its own job's config and evaluator (one core), so its checkpoint and report
            # are those of its job (dcgait adapt-study, adapt-transfer); its summary joins
            # this report
            name = {"adapt": "adapt_study"}.get(stage, stage)
            done = run_adapt_study(OmegaConf.create(compose(
                name, [*cfg[name], f"out={out / stage}"])))
            sections += [f"## {title}", "", f"<!-- claims:{stage} -->",
                         f"<!-- /claims:{stage} -->", "",
                         f"Every cell, arm and goal: `{done.name}/report.md`.", ""]
    report = "\n".join(["# Reproduction of the paper's experiments, and beyond", "",
                        *sections, *EFFECTS]) + "\n"
    atomic_write_text(out / "report.md", report)
    refresh(out)
    report = (out / "report.md").read_text()
    for line in report.splitlines():  # the claims; the tables are in the report
        if line.startswith(("**", "- vs ", "- **unseen", "- **validation", "- **test", "With ")):
            log.info(line)
    log.info(f"wrote {out / 'report.md'} and its figures and tables")


def _tuples(node) -> dict:
    return {k: tuple(v) if isinstance(v, list) else v
            for k, v in OmegaConf.to_container(node, resolve=True).items()}


if __name__ == "__main__":
    main()
