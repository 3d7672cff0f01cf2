"""Adapt a gait in a few trials: Bayesian optimization on the robot, a prior from offline data.

    dcgait adapt robot=normal 'damage=[LM:missing]'                 # the damage study's design
    dcgait adapt 'robot.tibia=[0.2,0.2,0.2,0.2,0.2,0.2]' design=unseen
    dcgait adapt 'damage=[LM:missing]' design=ite                   # Intelligent Trial and Error
    dcgait adapt 'damage=[RF.femur:passive]' adapt.prior=retrieval adapt.map=path/to/map.npz

``design`` (``conf/design/``) sets the loop as a study chose it; ``adapt.*`` overrides. Each
trial rolls out the gait the loop asks for (dcgait.adapt.Adaptation) on ``adapt.rollouts``
seeds of its own and tells it the mean reward and duty factors; it stops after
``adapt.trials`` trials or once IT&E's rule holds (``adapt.stop_ratio``). The prior:
``ite`` is a map of gaits with their rewards on the intact robot (the robot's repertoire, the
nearest preset's, or the library's gaits rolled out ``adapt.map_rollouts`` times on the
intact robot when there is none, cached); ``retrieval`` the library gaits of the nearest
contexts; ``learned`` a GP reward model of (gait, context) fitted on every library gait and
the map, predicting each map gait's reward on this robot; ``learned_library`` the same over
the map's gaits and the nearest contexts' library gaits. ``adapt.first=start`` makes the
first trial the library gait of the context nearest to the intact robot.
The chosen gait (the tried one with the highest posterior mean, or lower bound) is then
judged on ``adapt.fresh_rollouts`` rollouts no trial used.

Writes ``adapt.json`` (every trial: source, label, parameters, seeds, rewards, distances,
duty factors, predictions; the chosen one; the judgement; provenance), which ``dcgait render
source=.../adapt.json`` reads like infer's beams.json, and ``adapt.png`` (reward against
trials) into the Hydra run directory.
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
import statistics
from pathlib import Path

import hydra
import torch
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from dcgait._checks import is_count, is_number
from dcgait._io import atomic_write_text
from dcgait.adapt import (
    Adaptation,
    ITEPrior,
    KernelRewardModel,
    LearnedPrior,
    RetrievalPrior,
    UnloadedPrior,
    context_vector,
    load_map,
    map_from_gaits,
    save_map,
)
from dcgait.adapt.loop import ACQUISITIONS, RECOMMENDATIONS
from dcgait.features import FeatureSpec
from dcgait.jobs._cli import evaluator, exit_on_user_error, sim_config, terrain
from dcgait.library import load_libraries
from dcgait.provenance import file_sha256, provenance
from dcgait.robot import LEG_NAMES, PRESETS, JointFault, Morphology, nearest_preset

log = logging.getLogger("dcgait.adapt")

PRIORS = ("ite", "retrieval", "learned", "learned_library")
FIRSTS = ("prior", "start")
MAP_SEEDS, FRESH_SEEDS = 500_000, 900_000


def settings(cfg: DictConfig) -> dict:
    """``cfg.adapt`` checked; a bad value raises one line naming its key."""
    s = OmegaConf.to_container(cfg.adapt, resolve=True)

    def need(key: str, ok: bool, what: str) -> None:
        if not ok:
            raise ValueError(f"adapt.{key}={s[key]!r}: {what}")

    need("prior", s["prior"] in PRIORS, f"choose one of {', '.join(PRIORS)}")
    need("first", s["first"] in FIRSTS, f"choose one of {', '.join(FIRSTS)}")
    need("acquisition", s["acquisition"] in ACQUISITIONS,
         f"choose one of {', '.join(ACQUISITIONS)}")
    need("recommend", s["recommend"] in RECOMMENDATIONS,
         f"choose one of {', '.join(RECOMMENDATIONS)}")
    for key, low in (("trials", 1), ("rollouts", 1), ("map_rollouts", 1), ("retrieved", 1),
                     ("refine", 0), ("fresh_rollouts", 0)):
        need(key, is_count(s[key], low), f"need an integer >= {low}")
    for key, positive in (("kappa", False), ("noise_sd", True), ("local_weight", False),
                          ("local_lengthscale", True), ("refine_sd", True), ("unload", False),
                          ("hold", False)):
        need(key, is_number(s[key], positive), "need a finite number " + (
            "> 0" if positive else ">= 0"))
    need("unload", not s["unload"] or s["prior"] in ("ite", "learned"),
         f"needs adapt.prior ite or learned (it weighs the map's duty factors, which "
         f"{s['prior']}'s library gaits lack); set it to 0")
    need("stop_ratio", s["stop_ratio"] is None or (is_number(s["stop_ratio"], True)
                                                   and s["stop_ratio"] <= 1),
         "need a number in (0, 1], or null (only the trial budget stops)")
    need("libraries", isinstance(s["libraries"], list) and bool(s["libraries"]),
         "need a non-empty list of library files")
    need("repertoires", isinstance(s["repertoires"], list), "need a list of files")
    need("preset_repertoires", isinstance(s["preset_repertoires"], dict)
         and set(s["preset_repertoires"]) <= set(PRESETS), f"need a mapping of presets "
         f"({', '.join(PRESETS)}) to files")
    if s["map"] and not Path(s["map"]).expanduser().is_file():
        raise FileNotFoundError(f"map {s['map']}: no such file (adapt.map: a repertoire "
                                f".npz or a map .json with params, descriptors, rewards)")
    return s


def gait_map(s: dict, robot: Morphology, world, sim, ev, libraries, seed: int):
    """The IT&E map: ``adapt.map``, the robot's own repertoire, the repertoire of the preset
    nearest to it, or the library's gaits measured on the intact robot (cached); with the
    line that says which and the context (:func:`context_vector`) the map was measured in."""
    here = context_vector(robot.intact, world.obstacle_height)
    if s["map"]:
        return load_map(Path(s["map"]).expanduser()), f"map {s['map']}", here
    name = robot.name
    found = [Path(p).expanduser() for p in s["repertoires"] if Path(p).expanduser().is_file()]
    if found:
        return load_map(found[0]), f"map: the repertoire {found[0]}", \
            context_vector(robot.intact, 0.0)
    presets = {k: Path(v).expanduser() for k, v in s["preset_repertoires"].items()
               if Path(v).expanduser().is_file()}
    if presets:
        near = nearest_preset(robot, list(presets))
        return load_map(presets[near]), f"map: the repertoire of the nearest preset, {near}, " \
            f"{presets[near]}", context_vector(Morphology.preset(near), 0.0)
    params = torch.stack([ex.params_tensor() for ex in libraries])
    seeds = [seed + MAP_SEEDS + j for j in range(s["map_rollouts"])]
    # keyed by the gaits themselves: a library file rewritten with the same gaits (new
    # rewards, provenance) keeps its map
    gaits = hashlib.sha256(params.numpy().tobytes()).hexdigest()
    key = json.dumps({"robot": robot.intact.to_dict(), "terrain": world.to_dict(),
                      "sim": repr(sim), "gaits": gaits, "seeds": seeds}, sort_keys=True)
    digest = hashlib.sha256(key.encode()).hexdigest()[:16]
    cache = Path(s["map_cache"]) / f"map_{name}_{digest}.json"
    note = (f"map: no repertoire of the {name} robot (dcgait build-repertoire); the "
            f"{len(params)} library gaits rolled out {len(seeds)} times each on the intact "
            f"robot")
    if cache.is_file():
        return load_map(cache), f"{note}, cached in {cache}", here
    ev.progress = "map rollouts"
    built = map_from_gaits(ev, robot.intact, world, params, seeds,
                           [f"library {ex.id}" for ex in libraries], {"key": json.loads(key)})
    save_map(built, cache)
    return built, f"{note} (now cached in {cache})", here


def make_prior(s: dict, cfg: DictConfig, robot: Morphology, world, sim, ev, libraries):
    """The prior ``adapt.prior`` names, and a line saying what it rests on."""
    if s["prior"] == "retrieval":
        prior = RetrievalPrior.from_library(libraries, feature_spec(cfg), robot,
                                            world.obstacle_height, s["retrieved"],
                                            cfg.behavior)
        return prior, (f"retrieval: the {len(prior.candidates())} library gaits of the "
                       f"nearest contexts ({len(libraries)} in {len(s['libraries'])} files)")
    elites, where, measured = gait_map(s, robot, world, sim, ev, libraries, cfg.seed)
    prior, what = map_prior(s, cfg, robot, world, elites, where, measured, libraries)
    if s["unload"] and any(robot.missing_legs):
        lost = [leg for leg, gone in zip(LEG_NAMES, robot.missing_legs) if gone]
        prior = UnloadedPrior(prior, elites.descriptors, robot.missing_legs, s["unload"])
        what += (f"; lowered by {s['unload']} x how much each gait stood on "
                 f"{', '.join(lost)} (adapt.unload)")
    return prior, what


def map_prior(s: dict, cfg: DictConfig, robot: Morphology, world, elites, where: str,
              measured: torch.Tensor, libraries):
    """IT&E's prior over the map, or the learned one over its gaits (and, for
    ``learned_library``, the nearest contexts' library gaits)."""
    if s["prior"] == "ite":
        return ITEPrior(elites.params, elites.descriptors, elites.rewards), \
            f"ite: {where}; {len(elites)} gaits"
    model = KernelRewardModel.offline(libraries, elites, measured, seed=cfg.seed)
    near = None
    if s["prior"] == "learned_library":
        near = RetrievalPrior.from_library(libraries, feature_spec(cfg), robot,
                                           world.obstacle_height, s["retrieved"],
                                           cfg.behavior).candidates()
    prior = LearnedPrior.over_map(elites, model, context_vector(robot, world.obstacle_height),
                                  near)
    return prior, (f"{s['prior']}: a GP reward model of (gait, context) on {len(libraries)} "
                   f"library gaits and {len(elites)} map gaits, over the {where}"
                   + (f" and the {len(near)} library gaits of the nearest contexts"
                      if near is not None else ""))


def feature_spec(cfg: DictConfig) -> FeatureSpec:
    """The context features of the retrieval distance (``cfg.features``)."""
    return FeatureSpec(OmegaConf.to_container(cfg.features, resolve=True))


def start_gait(libraries, cfg: DictConfig, robot: Morphology, world) -> tuple[torch.Tensor, str]:
    """The gait the robot walks with before any trial: the library gait of the context nearest
    to the intact robot at this obstacle height (the studies' start gait), and its label."""
    near = RetrievalPrior.from_library(libraries, feature_spec(cfg), robot.intact,
                                       world.obstacle_height, 1, cfg.behavior).candidates()
    return near.params[0], f"nearest {near.labels[0]}"


def trial_of(loop: Adaptation, gait) -> int:
    """The index of the first trial of ``gait`` (the loop's own object)."""
    return next(i for i, t in enumerate(loop.trials) if t.gait is gait)


def plot(trials: list[dict], judged: dict | None, path: Path) -> Path:
    """Reward against trials: each trial, the best trial so far and the recommended gait's
    posterior mean; the chosen gait's fresh median."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = [d["trial"] for d in trials]
    fig, ax = plt.subplots(figsize=(6, 3.6))
    for source in sorted({d["source"] for d in trials}):
        pts = [(d["trial"], d["reward"]) for d in trials if d["source"] == source]
        ax.scatter(*zip(*pts), label=f"trial ({source})", s=22)
    ax.step(t, [d["best_trial"] for d in trials], where="post", label="best trial so far",
            color="0.5")
    ax.plot(t, [d["recommended_mean"] for d in trials], label="recommended: posterior mean",
            color="C3")
    if judged:
        ax.axhline(judged["median_reward"], ls="--", color="k",
                   label=f"chosen, fresh median ({len(judged['rewards'])} rollouts)")
    ax.set_xlabel("trial")
    ax.set_ylabel("reward (eq. 4)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def render(robot: Morphology, world, sim, trials: list[dict], chosen: dict, judged, out: Path,
           ) -> list[Path]:
    """``recovery.png``: the first trial's gait and the chosen one on the robot, frame by
    frame, on one seed (the judgement's first, else the chosen trial's); ``gait.gif``: the
    chosen gait's rollout."""
    from dcgait.pictures import animate, filmstrip

    seed = judged["seeds"][0] if judged else chosen["seeds"][0]
    first = trials[0]
    gaits = {f"trial 1 ({first['reward']:.2f})": torch.tensor(first["params"])}
    if chosen is not first:
        fresh = f"{judged['median_reward']:.2f} fresh" if judged else f"{chosen['reward']:.2f}"
        gaits[f"chosen: trial {chosen['trial']} ({fresh})"] = torch.tensor(chosen["params"])
    return [filmstrip(robot, world, gaits, out / "recovery.png", sim, seed),
            animate(robot, world, torch.tensor(chosen["params"]), out / "gait.gif", sim, seed)]


@hydra.main(config_path="../conf", config_name="adapt", version_base=None)
@exit_on_user_error
def main(cfg: DictConfig) -> None:
    s = settings(cfg)
    damage = cfg.damage if OmegaConf.is_list(cfg.damage) else [cfg.damage] if cfg.damage else []
    robot = Morphology(**OmegaConf.to_container(cfg.robot, resolve=True),
                       faults=[JointFault.coerce(OmegaConf.to_object(f) if OmegaConf.is_config(f)
                                                 else f) for f in damage])
    world, sim = terrain(cfg), sim_config(cfg)
    out = Path(HydraConfig.get().runtime.output_dir)
    design = HydraConfig.get().runtime.choices.get("design")
    log.info(f"{robot.name} robot, faults: {', '.join(map(str, robot.faults)) or 'none'}; "
             f"obstacles {world.obstacle_height:.3f} m; design {design}: {s['trials']} trials "
             f"of {s['rollouts']} rollout(s)")
    libraries = load_libraries(s["libraries"])
    start = start_gait(libraries, cfg, robot, world) if s["first"] == "start" else None
    with evaluator(cfg, sim) as ev:
        prior, what = make_prior(s, cfg, robot, world, sim, ev, libraries)
        log.info(f"prior {what}" + (f"; the first trial: the {start[1]}" if start else ""))
        loop = Adaptation(prior, noise_sd=s["noise_sd"] / math.sqrt(s["rollouts"]),
                          acquisition=s["acquisition"], kappa=s["kappa"],
                          local_weight=s["local_weight"],
                          local_lengthscale=s["local_lengthscale"], refine=s["refine"],
                          refine_sd=s["refine_sd"], stop_ratio=s["stop_ratio"],
                          max_trials=s["trials"], recommend=s["recommend"], hold=s["hold"],
                          seed=cfg.seed)
        ev.progress = None
        trials: list[dict] = []
        log.info("trial  source   reward  forward y (m)  best trial  recommended (posterior "
                 "mean)  highest prediction  gait")
        while not loop.done:
            gait = start[0] if start is not None and not trials else loop.ask()
            r = s["rollouts"]
            seeds = [cfg.seed + r * len(trials) + j for j in range(r)]
            params = gait if isinstance(gait, torch.Tensor) else gait.params
            results = ev.evaluate(robot, world, params.expand(r, -1), seeds)
            reward = statistics.fmean(x.reward for x in results)
            duty = torch.tensor([x.duty_factors for x in results]).mean(0)
            gait = loop.tell(gait, reward, duty).gait
            source, label = (("start", f"start: {start[1]}") if start is not None and not trials
                             else (gait.source, gait.label))
            best = loop.best()
            best_mean = float(loop.predict([best])[0])
            highest = loop.highest_prediction()
            recommended = 1 + trial_of(loop, best)
            trials.append({
                "rank": len(trials), "trial": len(trials) + 1, "source": source,
                "label": label, "params": params.tolist(), "seeds": seeds,
                "rewards": [x.reward for x in results], "x_dist": [x.x_dist for x in results],
                "y_dist": [x.y_dist for x in results], "fell": [x.fell for x in results],
                "duty_factors": duty.tolist(), "reward": reward,
                "median_reward": statistics.median(x.reward for x in results),
                "prior_mean": gait.prior_mean, "prior_sd": gait.prior_sd,
                "best_trial": max([reward] + [t["reward"] for t in trials]),
                "recommended": recommended, "recommended_mean": best_mean,
                "highest_prediction": highest})
            d = trials[-1]
            log.info(f"{d['trial']:5d}  {source:7s}  {reward:6.3f}  "
                     f"{statistics.median(d['y_dist']):13.3f}  {d['best_trial']:10.3f}  "
                     f"#{recommended:<3d} {best_mean:22.3f}  {highest:18.3f}  {label}")
        chosen = trials[trial_of(loop, loop.best())]
        judged = None
        if s["fresh_rollouts"]:
            fresh = [cfg.seed + FRESH_SEEDS + i for i in range(s["fresh_rollouts"])]
            results = ev.evaluate(robot, world, torch.tensor(chosen["params"]).expand(
                len(fresh), -1), fresh)
            judged = {"seeds": fresh, "rewards": [x.reward for x in results],
                      "y_dist": [x.y_dist for x in results],
                      "x_dist": [x.x_dist for x in results],
                      "median_reward": statistics.median(x.reward for x in results),
                      "median_forward": statistics.median(x.y_dist for x in results)}
    doc = {"robot": robot.to_dict(), "terrain": world.to_dict(), "behavior": cfg.behavior,
           "design": design, "prior": what, "stop_reason": loop.stop_reason,
           "chosen": chosen["rank"], "judged": judged,
           # "beams": the trials, in the shape of infer's beams.json, so dcgait render reads it
           "beams": trials,
           "provenance": provenance(OmegaConf.to_container(cfg, resolve=True), cfg.seed,
                                    libraries={str(p): file_sha256(p)
                                               for p in s["libraries"]})}
    path = out / "adapt.json"
    atomic_write_text(path, json.dumps(doc, indent=1) + "\n")
    picture = plot(trials, judged, out / "adapt.png")
    if cfg.render:
        for written in render(robot, world, sim, trials, chosen, judged, out):
            log.info(f"wrote {written}")
    log.info(f"stopped after {len(trials)} trials ({loop.stop_reason}); chosen: trial "
             f"#{chosen['trial']} ({chosen['label']}), posterior mean "
             f"{trials[-1]['recommended_mean']:.3f}"
             + (f"; on {len(judged['rewards'])} fresh rollouts: median reward "
                f"{judged['median_reward']:.3f}, forward {judged['median_forward']:.2f} m"
                if judged else ""))
    log.info(f"wrote {path} and {picture}; dcgait render source={path} draws the chosen gait")


if __name__ == "__main__":
    main()
