"""Build a repertoire of diverse gaits for one robot: CVT-MAP-Elites (pyribs) over the CPG
parameters with the six legs' duty factors as the behavior descriptor.

    dcgait build-repertoire                          # normal robot, flat ground
    dcgait build-repertoire robot=tall evaluator=serial
    dcgait build-repertoire repertoire.rollouts=30000   # extend a finished build
    dcgait build-repertoire repertoire=tiny path=/tmp/rep.npz
    dcgait build-repertoire path='${data:repertoire_normal.npz}'  # the shipped one

Resumable: the build checkpoints every ``repertoire.checkpoint_every`` iterations to
``checkpoint``; the same command resumes it and ends with the same repertoire as an
uninterrupted build. A larger ``repertoire.rollouts`` continues a finished one. The
repertoire file (``path``, compressed .npz with its provenance) is rewritten at every
checkpoint; TensorBoard (coverage, QD-score, best reward) logs to ``log_dir``.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import hydra
from omegaconf import DictConfig, OmegaConf

from dcgait.jobs._cli import evaluator, exit_on_user_error, sim_config, terrain
from dcgait.provenance import provenance
from dcgait.repertoire import MapElites, RepertoireConfig
from dcgait.robot import Morphology

log = logging.getLogger("dcgait.build-repertoire")


@hydra.main(config_path="../conf", config_name="build_repertoire", version_base=None)
@exit_on_user_error
def main(cfg: DictConfig) -> None:
    config = RepertoireConfig(**OmegaConf.to_container(cfg.repertoire, resolve=True))
    robot = Morphology(**OmegaConf.to_container(cfg.robot, resolve=True))
    record = provenance(OmegaConf.to_container(cfg, resolve=True), config.seed)
    path = Path(cfg.path)
    with evaluator(cfg, sim_config(cfg)) as ev:
        build = MapElites(ev, robot, terrain(cfg), config, checkpoint=cfg.checkpoint,
                          log_dir=cfg.log_dir, output=path, provenance=record)
        repertoire = build.run()
    summary = repertoire.provenance["build"]
    log.info(f"repertoire {path}: {len(repertoire)} elites, coverage {summary['coverage']:.3f}, "
             f"QD-score {summary['qd_score']:.1f}, best reward {summary['best_reward']:.3f}, "
             f"{summary['rollouts_spent']} rollouts in {summary['wall_s'] / 60:.1f} min")
    log.info("summary " + json.dumps(summary))


if __name__ == "__main__":
    main()
