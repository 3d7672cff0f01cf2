"""The adaptation studies: every arm adapts a gait to each damaged robot
(:mod:`dcgait.studies.adapt`), or to each robot no library holds
(:mod:`dcgait.studies.adapt_transfer`, config ``adapt_transfer``), within the same trial
budget; judged on fresh rollouts.

    dcgait adapt-study                                   # dcgait/conf/adapt_study.yaml
    dcgait adapt-study study.runs=1 'study.conditions=[LM_missing]' out=/tmp/a
    dcgait adapt-study report_only=true                  # rewrite the report
    dcgait adapt-transfer                                # unseen robots and new heights
    dcgait adapt-transfer part=1/2 out=/tmp/b            # every second cell, in parallel;
    dcgait adapt-transfer 'merge=[/tmp/b]' report_only=true  # then join /tmp/b's work

Resumable: the same command continues from ``out/checkpoint.json``.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import hydra
from omegaconf import DictConfig, OmegaConf

from dcgait.adapt import load_damage_rollouts, load_map
from dcgait.factor_graph import load_checkpoint
from dcgait.features import FeatureSpec
from dcgait.jobs._cli import evaluator, exit_on_user_error, sim_config
from dcgait.library import load_libraries
from dcgait.provenance import file_sha256, provenance
from dcgait.registry import EXPANDED_MODEL, expanded_model
from dcgait.studies.adapt import AdaptStudy, AdaptStudyConfig
from dcgait.studies.adapt_transfer import TransferStudy, TransferStudyConfig

log = logging.getLogger("dcgait.adapt_study")


def ceilings(paths) -> dict[str, float]:
    """Cell name -> a fresh median beside the arms, from the reports that exist: the damage
    ceilings of the repertoire reports (``scripts/repertoire_report.py``), or the GA from
    scratch on the damaged robots (``scripts/damage_ga.py``), both ``damage.conditions``."""
    found = {}
    for path in map(Path, filter(None, (paths or {}).values())):
        if path.is_file():
            report = json.loads(path.read_text())
            found.update({r["condition"]: r["fresh_median"]
                          for r in report.get("damage", {}).get("conditions", [])})
    return found


@hydra.main(config_path="../conf", config_name="adapt_study", version_base=None)
@exit_on_user_error
def main(cfg: DictConfig) -> None:
    run_study(cfg)


def run_study(cfg: DictConfig) -> Path:
    """The study of an ``adapt_study`` config (run, or its report rewritten with
    ``report_only``) into ``cfg.out``; also ``dcgait reproduce stages=[adapt]``'s."""
    transfer = cfg.get("cells", "damage") == "transfer"
    config = (TransferStudyConfig if transfer else AdaptStudyConfig).from_dict(
        OmegaConf.to_container(cfg.study, resolve=True))
    part = _part(cfg.get("part"))
    repertoires = {r: Path(cfg.repertoires[r]) for r in config.robots
                   if r in cfg.repertoires}
    missing = [r for r in config.robots if r not in repertoires or not repertoires[r].is_file()]
    if missing:
        raise FileNotFoundError(f"repertoires.{missing[0]}: no repertoire file "
                                f"({cfg.repertoires.get(missing[0])}); dcgait build-repertoire")
    maps = {r: load_map(p) for r, p in repertoires.items()}
    damage_paths = {r: Path(p) for r, p in (cfg.damage_rollouts or {}).items()
                    if r in config.robots and Path(p).is_file()}
    damage = {r: load_damage_rollouts(p) for r, p in damage_paths.items()}
    for r, data in damage.items():
        data.check_map(maps[r])
    libraries = load_libraries(list(cfg.libraries))
    sim = sim_config(cfg)
    record = provenance(OmegaConf.to_container(cfg, resolve=True), config.seed,
                        libraries={str(p): file_sha256(p) for p in cfg.libraries},
                        repertoires={r: file_sha256(p) for r, p in repertoires.items()},
                        damage_rollouts={r: file_sha256(p) for r, p in damage_paths.items()})
    paper_model = None
    if "paper" in config.arms:  # the paper's protocol searches the expanded model
        path = expanded_model(EXPANDED_MODEL)
        paper_model, trained = load_checkpoint(path)
        record["paper_model"] = {"path": str(path), "sha256": file_sha256(path),
                                 "git_revision": trained.get("git_revision")}
    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    with evaluator(cfg, sim) as ev:
        study = (TransferStudy if transfer else AdaptStudy)(
            config, ev, libraries, maps,
            FeatureSpec(OmegaConf.to_container(cfg.features, resolve=True)),
            out, record, log.info, cfg.behavior, damage, paper_model)
        study.ceilings = ceilings(cfg.get("ceilings"))
        study.ga_ceilings = ceilings({"ga": cfg.get("ga_ceilings")})
        for other in cfg.get("merge") or []:
            log.info(f"merged {study.absorb(Path(other) / 'checkpoint.json')} records of {other}")
        if not cfg.report_only:
            study.run(after_cell=study.write, part=part)
        study.write()
    log.info(f"wrote {out}/report.md, rollouts.csv, adapt.png, provenance.json")
    return out


def _part(text) -> tuple[int, int]:
    """``"i/n"`` (this process runs the cells of index i modulo n) or none: all cells."""
    if text in (None, ""):
        return 0, 1
    try:
        i, n = (int(v) for v in str(text).split("/"))
    except ValueError:
        i, n = -1, 0
    if not 0 <= i < n:
        raise ValueError(f"part={text!r}: need i/n with 0 <= i < n, e.g. part=0/2")
    return i, n


if __name__ == "__main__":
    main()
