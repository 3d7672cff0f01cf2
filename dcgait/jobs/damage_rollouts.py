"""Roll a repertoire's gaits out on every damaged robot of a damage set: the offline data of
the adaptation's damage prior (:class:`dcgait.adapt.DamagePrior`).

    dcgait damage-rollouts                                # normal robot, the field set
    dcgait damage-rollouts preset=tall evaluator=serial
    dcgait damage-rollouts path='${data:damage_rollouts_normal.npz}'   # the shipped one

Resumable: the output is rewritten after each condition and a rerun continues it.
"""

from __future__ import annotations

import logging
from pathlib import Path

import hydra
from omegaconf import DictConfig, OmegaConf

from dcgait.adapt import choose_gaits, load_map, measure_damage
from dcgait.jobs._cli import evaluator, exit_on_user_error, sim_config, terrain
from dcgait.provenance import file_sha256, provenance
from dcgait.robot import damage_set

log = logging.getLogger("dcgait.damage-rollouts")


@hydra.main(config_path="../conf", config_name="damage_rollouts", version_base=None)
@exit_on_user_error
def main(cfg: DictConfig) -> None:
    robots = [(name[len(cfg.preset) + 1:], robot) for name, robot in damage_set(cfg.set)
              if name.startswith(f"{cfg.preset}_")]
    if not robots:
        raise ValueError(f"preset={cfg.preset}: not a robot of damage set {cfg.set}")
    for key in ("best", "per_leg", "rollouts"):
        if not isinstance(cfg[key], int) or cfg[key] < (1 if key == "rollouts" else 0):
            raise ValueError(f"{key}={cfg[key]!r}: need a whole number >= "
                             f"{1 if key == 'rollouts' else 0}")
    gait_map = load_map(cfg.map)
    gaits = choose_gaits(gait_map, cfg.best, cfg.per_leg)
    record = provenance(OmegaConf.to_container(cfg, resolve=True), cfg.seed,
                        map_sha256=file_sha256(cfg.map))
    path = Path(cfg.path)
    log.info(f"{cfg.preset}: {len(gaits)} gaits x {len(robots)} conditions x {cfg.rollouts} "
             f"rollouts -> {path}")
    with evaluator(cfg, sim_config(cfg)) as ev:
        data = measure_damage(ev, gait_map, robots, terrain(cfg), gaits,
                              lambda k: [cfg.seed + 1000 * k + r for r in range(cfg.rollouts)],
                              path, record, log.info)
    log.info(f"wrote {path}: {len(data.conditions)} conditions x {len(data.gaits)} gaits")


if __name__ == "__main__":
    main()
