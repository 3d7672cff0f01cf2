"""Infer gaits: factor graph -> beam search -> 8 seeded rollouts per beam -> the best median.

    python scripts/infer.py                                     # normal robot, flat ground
    python scripts/infer.py robot=tall terrain.obstacle_height=0.03
    python scripts/infer.py checkpoint=outputs/.../model.pt evaluator=serial
    python scripts/infer.py 'damage=[LM.femur:locked:0.3]'    # a seized joint (expanded model)
    python scripts/infer.py 'damage=[RF.tibia:torque:0.1]'    # a motor at 10 % of its torque
    python scripts/infer.py search=adapt 'damage=[LM.femur:locked:0.3]'  # 16 screened proposals
    python scripts/infer.py render=true                  # and gait.gif of the chosen gait

With ``search=adapt`` (``conf/search/adapt.yaml``) the same 64 rollouts judge 16 proposals
(the 8 beams, then 8 draws from the model's distributions) on 2 rollouts each and the 4 best
on 8 more (dcgait.verify.screen): on robots with a failed joint this beats the gait the robot
ran before the damage far more often than the beams alone (README, "Beyond the paper").

Writes ``beams.json`` (every candidate's source, parameters, log-likelihood, rollout rewards
and median, the chosen one, provenance) into the Hydra run directory and prints a table.
"""

from __future__ import annotations

import json
import logging
import time
from pathlib import Path

import hydra
import torch
from _cli import evaluator, exit_on_user_error, sim_config, terrain
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from dcgait._io import atomic_write_text
from dcgait.factor_graph import load_checkpoint
from dcgait.pictures import animate
from dcgait.provenance import provenance
from dcgait.registry import DEFAULT_MODEL, EXPANDED_MODEL, expanded_model
from dcgait.robot import JointFault, Morphology
from dcgait.search import infer_candidates
from dcgait.seeds import SeedPlan
from dcgait.verify import SCREEN_KEYS, check_screen_budget, median_reward, screen, verify

log = logging.getLogger("dcgait.infer")


@hydra.main(config_path="../conf", config_name="infer", version_base=None)
@exit_on_user_error
def main(cfg: DictConfig) -> None:
    damage = cfg.damage if OmegaConf.is_list(cfg.damage) else [cfg.damage] if cfg.damage else []
    robot = Morphology(**OmegaConf.to_container(cfg.robot, resolve=True),
                       faults=[JointFault.coerce(OmegaConf.to_object(f) if OmegaConf.is_config(f)
                                                 else f) for f in damage])
    world = terrain(cfg)
    checkpoint = cfg.checkpoint or (expanded_model(EXPANDED_MODEL) if robot.faults
                                    else DEFAULT_MODEL)
    model, _, model_provenance = load_checkpoint(checkpoint)
    if robot.faults and not any(model.spec.damage_thresholds.values()):
        raise ValueError(f"damage={[f.to_dict() for f in robot.faults]}: checkpoint "
                         f"{checkpoint} has no damage features, so it would infer the intact "
                         f"robot's gait; leave checkpoint unset for the expanded model")
    search = cfg.search
    if search.candidates < search.width:
        raise ValueError(f"search.candidates={search.candidates} is less than search.width="
                         f"{search.width}: the candidates are the beams and then draws")
    if search.candidates > search.width:
        check_screen_budget({k: search[k] for k in SCREEN_KEYS}, "search")
    start = time.perf_counter()
    levels, params, loglik = infer_candidates(
        model, model.spec, model.discretization, robot, world.obstacle_height, cfg.behavior,
        search.width, search.candidates, torch.Generator().manual_seed(search.seed))
    query_ms = 1e3 * (time.perf_counter() - start)
    plan = SeedPlan(search.seed)  # the studies' seed plan: choosing and screening seeds apart
    seeds = plan.protocol(search.rollouts)
    log.info(f"{robot.name} robot, obstacles {world.obstacle_height:.3f} m: {len(params)} "
             f"candidates inferred in {query_ms:.2f} ms; rolling each out on "
             f"{search.rollouts} seeds")
    with evaluator(cfg, sim_config(cfg)) as ev:
        ev.progress = "rollouts"
        if search.candidates > search.width:
            results, chosen = screen(params, robot, world, ev,
                                     plan.screen(search.screen_rollouts), seeds, search.keep)
        else:
            results, chosen = verify(params, robot, world, ev, seeds)
    beams = [{"rank": i, "source": "beam" if i < search.width else "draw",
              "log_likelihood": float(loglik[i]), "levels": levels[i].tolist(),
              "params": params[i].tolist(), "seeds": [r.seed for r in rs],
              "rewards": [r.reward for r in rs], "x_dist": [r.x_dist for r in rs],
              "y_dist": [r.y_dist for r in rs], "fell": [r.fell for r in rs],
              "median_reward": median_reward(rs)} for i, rs in enumerate(results)]
    out = Path(HydraConfig.get().runtime.output_dir) / "beams.json"
    doc = {"robot": robot.to_dict(), "terrain": world.to_dict(), "behavior": cfg.behavior,
           "chosen": chosen, "query_ms": query_ms, "beams": beams,
           "provenance": provenance(OmegaConf.to_container(cfg, resolve=True),
                                    cfg.search.seed, checkpoint=str(checkpoint),
                                    model=model_provenance.get("git_revision"))}
    atomic_write_text(out, json.dumps(doc, indent=1) + "\n")
    log.info(f"{robot.name} robot, obstacles {world.obstacle_height:.3f} m, behavior "
             f"{cfg.behavior}: {len(beams)} candidates in {query_ms:.2f} ms (Python, first call)")
    log.info(" rank source  log-lik  median reward  y_dist (median)  fell")
    for b in beams:
        mark = "*" if b["rank"] == chosen else " "
        y = sorted(b["y_dist"])[len(b["y_dist"]) // 2]
        log.info(f"{mark}{b['rank']:4d} {b['source']:6s} {b['log_likelihood']:8.2f} "
                 f"{b['median_reward']:14.3f} {y:16.3f} {sum(b['fell']):5d}/{len(b['fell'])}")
    log.info(f"chosen candidate {chosen} ({beams[chosen]['source']}); wrote {out}")
    if cfg.render:
        gif = animate(robot, world, params[chosen], out.parent / "gait.gif", sim_config(cfg),
                      seed=seeds[0])
        log.info(f"wrote {gif} (the chosen gait, seed {seeds[0]})")
    if robot.faults and search.candidates == search.width:
        log.info("hint: search=adapt spends the same rollouts on 16 screened proposals, which "
                 "adapts to a failed joint far more often (README, 'Beyond the paper')")


if __name__ == "__main__":
    main()
