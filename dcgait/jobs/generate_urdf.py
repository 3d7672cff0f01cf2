"""Render hexapod URDFs with xacro and report each robot's leg features.

    dcgait urdf                     # urdf/normal.urdf
    dcgait urdf robot=tall          # urdf/tall.urdf
    dcgait urdf +all=true           # every preset
    dcgait urdf 'robot.tibia=[0.1,0.12,0.12,0.12,0.12,0.12]' robot.name=mine
"""

from __future__ import annotations

import logging

import hydra
from omegaconf import DictConfig, OmegaConf

from dcgait.jobs._cli import exit_on_user_error
from dcgait.kinematics import LEG_FEATURE_NAMES, leg_features
from dcgait.robot import LEG_NAMES, PRESETS, Morphology, write_urdf

log = logging.getLogger("dcgait.urdf")


@hydra.main(config_path="../conf", config_name="generate_urdf", version_base=None)
@exit_on_user_error
def main(cfg: DictConfig) -> None:
    if cfg.get("all", False):
        robots = list(PRESETS.values())
    else:
        robots = [Morphology(**OmegaConf.to_container(cfg.robot, resolve=True))]
    # Validate everything before writing anything.
    features = [leg_features(m) for m in robots]
    for morphology, feats in zip(robots, features):
        path = write_urdf(morphology)
        log.info(f"{path}")
        log.info("  leg  " + "  ".join(f"{n:>7}" for n in LEG_FEATURE_NAMES) + "  (metres)")
        for leg, row in zip(LEG_NAMES, feats.tolist()):
            log.info(f"  {leg:<4} " + "  ".join(f"{v:7.4f}" for v in row))


if __name__ == "__main__":
    main()
