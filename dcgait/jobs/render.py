"""Render one gait: a filmstrip of PyBullet frames and its CPG limit cycles and leg phases.

    dcgait render source=outputs/2026-12-13/10-00-00/beams.json [beam=3]
    dcgait render source=normal_h0.050_s0          # a library entry by id
    dcgait render source=repertoire:normal:12 'damage=[RB:missing]'   # elite 12, a leg lost

``source=repertoire:<robot>[:<elite>]`` takes a shipped repertoire's elite (its best without
an index) on that robot on flat ground; ``damage`` (faults as for ``dcgait adapt``) is
inflicted on whichever robot the source names.

Writes ``gait.gif`` (the rollout from a camera that follows the robot, real time),
``filmstrip.png`` and ``limit_cycles.png`` into the Hydra run directory.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import hydra
import torch
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from dcgait.jobs._cli import exit_on_user_error, sim_config, terrain
from dcgait.library import BehaviorLibrary
from dcgait.pictures import animate, filmstrip, plot_limit_cycles
from dcgait.repertoire import Repertoire
from dcgait.robot import PRESETS, Morphology


def load_gait(cfg: DictConfig) -> tuple[str, Morphology, dict, torch.Tensor]:
    """(label, robot, terrain settings, params) from a beams.json file (its candidate's
    label, e.g. ``library gait normal_h0.000_s1``) or a library id."""
    source = Path(str(cfg.source))
    if source.suffix == ".json":
        if not source.is_file():
            raise ValueError(f"source={source}: no such beams.json")
        doc = json.loads(source.read_text())
        index = doc["chosen"] if cfg.beam is None else int(cfg.beam)
        if not 0 <= index < len(doc["beams"]):
            raise ValueError(f"beam={index}: the file has beams 0..{len(doc['beams']) - 1}")
        candidate = doc["beams"][index]
        return (candidate.get("label", f"beam {index}"), Morphology(**doc["robot"]),
                doc["terrain"], torch.tensor(candidate["params"], dtype=torch.float64))
    if str(cfg.source).startswith("repertoire:"):
        return repertoire_gait(str(cfg.source))
    example = BehaviorLibrary.load(cfg.library.path)[str(cfg.source)]
    return example.id, example.morphology, example.terrain, example.params_tensor()


def repertoire_gait(source: str) -> tuple[str, Morphology, dict, torch.Tensor]:
    """``repertoire:<robot>[:<elite>]``: that shipped repertoire's elite (else its best)."""
    _, robot, *index = source.split(":")
    if robot not in PRESETS or len(index) > 1 or (index and not index[0].isdigit()):
        raise ValueError(f"source={source}: expected repertoire:<robot>[:<elite index>] with "
                         f"a robot of {sorted(PRESETS)}")
    rep = Repertoire.shipped(robot)
    elite = int(index[0]) if index else int(rep.best(1))
    if elite >= len(rep):
        raise ValueError(f"source={source}: the {robot} repertoire has elites 0..{len(rep) - 1}")
    return (f"repertoire elite {elite}", Morphology.preset(robot),
            {"obstacle_height": rep.obstacle_height}, rep.params[elite])


log = logging.getLogger("dcgait.render")


@hydra.main(config_path="../conf", config_name="render", version_base=None)
@exit_on_user_error
def main(cfg: DictConfig) -> None:
    label, robot, world, params = load_gait(cfg)
    if cfg.damage:
        robot = robot.with_faults([str(f) for f in cfg.damage])
        label = f"{label}, {', '.join(map(str, cfg.damage))}"
    sim = sim_config(cfg)
    out = Path(HydraConfig.get().runtime.output_dir)
    strip = filmstrip(robot, terrain(cfg, **world), {label: params}, out / "filmstrip.png", sim,
                      seed=cfg.seed, frames=cfg.frames)
    cycles = plot_limit_cycles(params, out / "limit_cycles.png", sim.make_cpg(), sim.duration,
                               sim.control_hz, sim.cpg_substeps)
    written = [strip, cycles]
    if cfg.gif:
        written.append(animate(robot, terrain(cfg, **world), params, out / "gait.gif", sim,
                               seed=cfg.seed, fps=cfg.fps))
    log.info("wrote " + ", ".join(str(p) for p in written))


if __name__ == "__main__":
    main()
