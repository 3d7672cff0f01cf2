"""Infer gaits: the model's beams and the library's nearest gaits, judged by the same rollouts.

    dcgait infer                                     # normal robot, flat ground
    dcgait infer robot=tall terrain.obstacle_height=0.03
    dcgait infer search=paper                        # the paper's method: its factor
                                                     # graph's 8 beams x 8 rollouts
    dcgait infer model=paper                         # the paper's factor graph's beams
    dcgait infer checkpoint=outputs/.../model.pt evaluator=serial
    dcgait infer 'damage=[LM.femur:locked:0.3]'    # a seized joint (expanded model)
    dcgait infer 'damage=[RF.tibia:torque:0.1]'    # a motor at 10 % of its torque
    dcgait infer search=adapt 'damage=[LM.femur:locked:0.3]'  # beams and draws
    dcgait infer render=true                  # and gait.gif of the chosen gait

By default (``conf/search/default.yaml``, ``conf/model/modes.yaml``) the gait-mode model's 8
beams (:mod:`dcgait.gait_modes`: whole library gaits ranked for the context, and variants of
them; those among the nearest 8 are replaced by the next) and the 8 library gaits nearest the
context (``library.path``) are screened on 2 rollouts each; the nearest library gait and the
best other go on to 16 more, and the other is chosen only with a higher median over those 16
(dcgait.inference; 64 rollouts, the paper's budget), so the answer falls back to re-using the
library unless rollouts that did not select a challenger show it better
(``scripts/infer_study.py`` measures it). ``search=paper`` is the paper's method: its factor
graph's 8 beams on 8 rollouts each (``search=paper model=modes`` judges the gait modes' beams
so). A damaged robot is answered by the expanded factor graph, whose features include the
faults. ``search=adapt`` screens the beams and 8 draws from the model's distributions: on
robots with a failed joint this beats the gait the robot ran before the damage far more often
than the beams alone (`docs/results.md`, "Unseen robots and failed joints").

Writes ``beams.json`` (every candidate's source, label and provenance, parameters, the model's
log-likelihood for its own proposals, rollout rewards and distances, the chosen one, the
rollout plan, provenance) into the Hydra run directory and prints a table.
"""

from __future__ import annotations

import json
import logging
import statistics
import time
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from dcgait._io import atomic_write_text
from dcgait.inference import ProposalPlan, judge, propose
from dcgait.jobs._cli import evaluator, exit_on_user_error, sim_config, terrain
from dcgait.library import BehaviorLibrary
from dcgait.pictures import animate
from dcgait.provenance import file_sha256, provenance
from dcgait.registry import DEFAULT_MODEL, DEFAULT_MODES, EXPANDED_MODEL, expanded_model, load_model
from dcgait.robot import JointFault, Morphology
from dcgait.verify import median_reward

log = logging.getLogger("dcgait.infer")


def describe_faults(robot: Morphology) -> str:
    """``none`` or e.g. ``LM.femur locked at 0.30 rad, RF.tibia at 10 % torque``."""
    return ", ".join(f"{f.leg}.{f.joint} locked at {f.locked:.2f} rad" if f.locked is not None
                     else f"{f.leg}.{f.joint} at {100 * f.torque:.0f} % torque"
                     for f in robot.faults) or "none"


def model_kind(cfg: DictConfig) -> str:
    """``modes`` or ``paper``: the ``model`` group's, except that ``search=paper`` without a
    ``model=`` of the user's own is the paper's method whole, its factor graph included."""
    choices, overrides = HydraConfig.get().runtime.choices, HydraConfig.get().overrides.task
    if choices.get("search") == "paper" and not any(o.startswith("model=") for o in overrides):
        return "paper"
    return cfg.model.kind


@hydra.main(config_path="../conf", config_name="infer", version_base=None)
@exit_on_user_error
def main(cfg: DictConfig) -> None:
    damage = cfg.damage if OmegaConf.is_list(cfg.damage) else [cfg.damage] if cfg.damage else []
    robot = Morphology(**OmegaConf.to_container(cfg.robot, resolve=True),
                       faults=[JointFault.coerce(OmegaConf.to_object(f) if OmegaConf.is_config(f)
                                                 else f) for f in damage])
    world = terrain(cfg)
    plan = ProposalPlan.from_mapping(OmegaConf.to_container(cfg.search, resolve=True))
    checkpoint = cfg.checkpoint or (expanded_model(EXPANDED_MODEL) if robot.faults
                                    else DEFAULT_MODES if model_kind(cfg) == "modes"
                                    else DEFAULT_MODEL)
    model, model_provenance = load_model(checkpoint)
    if robot.faults and not any(model.spec.damage_thresholds.values()):
        raise ValueError(f"damage={[f.to_dict() for f in robot.faults]}: checkpoint "
                         f"{checkpoint} has no damage features, so it would infer the intact "
                         f"robot's gait; leave checkpoint unset for the expanded model")
    library = BehaviorLibrary.load(cfg.library.path) if plan.retrieved else []
    sources = {"model": str(checkpoint), "model_git_revision":
               model_provenance.get("git_revision")}
    if plan.retrieved:  # the file as read: another job may rewrite it
        sources |= {"library": str(cfg.library.path),
                    "library_sha256": file_sha256(cfg.library.path)}
    start = time.perf_counter()
    proposals = propose(model, library, robot, world.obstacle_height, cfg.behavior, plan)
    query_ms = 1e3 * (time.perf_counter() - start)
    sim = sim_config(cfg)
    log.info(f"{robot.name} robot, faults: {describe_faults(robot)}; obstacles "
             f"{world.obstacle_height:.3f} m; behavior {cfg.behavior}")
    log.info(f"model {checkpoint}" + (f"; library {cfg.library.path} ({len(library)} gaits)"
                                      if plan.retrieved else ""))
    log.info(f"rollout plan: {plan.describe()}; {sim.duration - sim.startup:.1f} s scored "
             f"per rollout; proposals in {query_ms:.1f} ms")
    with evaluator(cfg, sim) as ev:
        ev.progress = "rollouts"
        results, chosen = judge(proposals, robot, world, ev, plan)
    beams = [{"rank": i, "source": p.source, "label": p.label, "provenance": p.provenance,
              "log_likelihood": p.log_likelihood,
              "levels": None if p.levels is None else p.levels.tolist(),
              "params": p.params.tolist(), "seeds": [r.seed for r in rs],
              "rewards": [r.reward for r in rs], "x_dist": [r.x_dist for r in rs],
              "y_dist": [r.y_dist for r in rs], "fell": [r.fell for r in rs],
              "median_reward": median_reward(rs)}
             for i, (p, rs) in enumerate(zip(proposals, results, strict=True))]
    out = Path(HydraConfig.get().runtime.output_dir) / "beams.json"
    doc = {"robot": robot.to_dict(), "terrain": world.to_dict(), "behavior": cfg.behavior,
           "plan": plan.describe(), "chosen": chosen, "query_ms": query_ms, "beams": beams,
           "provenance": provenance(OmegaConf.to_container(cfg, resolve=True), plan.seed,
                                    **sources)}
    atomic_write_text(out, json.dumps(doc, indent=1) + "\n")
    width = max(len(b["label"]) for b in beams)
    log.info(f"  #  {'source':{width}s}  log-lik  rollouts  median reward  forward y (m)  "
             f"sideways |x| (m)  fell")
    for b in beams:
        log.info(f"{'*' if b['rank'] == chosen else ' '}{b['rank']:2d}  {b['label']:{width}s}  "
                 + ("      -" if b["log_likelihood"] is None else f"{b['log_likelihood']:7.1f}")
                 + f"  {len(b['rewards']):8d}  {b['median_reward']:13.3f}  "
                 f"{statistics.median(b['y_dist']):13.3f}  "
                 f"{statistics.median(abs(x) for x in b['x_dist']):16.3f}  "
                 f"{sum(b['fell']):2d}/{len(b['fell'])}")
    best = beams[chosen]
    log.info(f"chosen: {best['label']} (#{chosen}): median reward {best['median_reward']:.3f}, "
             f"forward {statistics.median(best['y_dist']):.2f} m (medians over its "
             f"{len(best['rewards'])} rollouts); wrote {out}")
    if cfg.render:
        gif = animate(robot, world, proposals[chosen].params, out.parent / "gait.gif", sim,
                      seed=best["seeds"][0])
        log.info(f"wrote {gif} (the chosen gait, seed {best['seeds'][0]})")
    if robot.faults and not plan.draws:
        log.info("hint: search=adapt screens draws from the model's distributions beside the "
                 "beams, which adapts to a failed joint far more often than the beams alone "
                 "(README, 'Beyond the paper')")


if __name__ == "__main__":
    main()
