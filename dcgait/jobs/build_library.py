"""Build the offline behavior library: one steady-state GA run per (robot, height, seed).

    dcgait build-library                       # the paper's 27 examples
    dcgait build-library library=expanded      # 150 over sampled/damaged robots
    dcgait build-library library=adapted       # 240 failed joints, warm-started
    dcgait build-library evaluator=ray         # on a Ray cluster (evaluator.address)
    dcgait build-library ga.generations=20 library.path=/tmp/lib.json

One job per (robot, height) as a Hydra multirun, locally in parallel with joblib:

    dcgait build-library -m hydra/launcher=joblib evaluator=serial \\
        library.only_robot=normal,tall library.only_height=0.0,0.01,0.02,0.03,0.04,0.05

On a SLURM cluster (``pip install hydra-submitit-launcher``), one job per shard:

    dcgait build-library -m library=expanded hydra/launcher=submitit_slurm \\
        evaluator=pool library.shards=30 'library.shard=range(0,30)'

Jobs add their entries to the same library file (on a shared file system) under a file
lock.

Resumable: finished entries (by id) are skipped, an interrupted entry resumes from its GA
checkpoint in ``library.checkpoint_dir``. With ``library.honest_rollouts`` (8 by default)
every entry's ``reward`` is then its gait's median on that many seeds no choice saw; entries
of an older file are judged so too, so running the job on a finished library relabels it.
The library file is rewritten atomically after every entry, with the run's provenance
inside.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import logging
from pathlib import Path

import hydra
from omegaconf import DictConfig, OmegaConf
from tqdm import tqdm

from dcgait.ga import GAConfig
from dcgait.jobs._cli import evaluator, exit_on_user_error, sim_config, terrain
from dcgait.library import BehaviorLibrary, Example, example_id
from dcgait.plans import adapted_plan, honest_reward, learn_example, sampled_plan
from dcgait.provenance import provenance
from dcgait.robot import Morphology


def planned_entries(cfg: DictConfig) -> list[tuple[Morphology, float, int, Example | None]]:
    """(robot, obstacle height, GA seed, warm start or None) of every entry, in build order:
    the preset groups of ``library.entries``, then the robots ``library.sampled`` draws
    (:func:`sampled_plan`), then the damaged presets of ``library.adapted``
    (:func:`adapted_plan`, warm-started from ``library.adapted_from``).

    ``library.only_robot`` / ``library.only_height`` keep a subset: one multirun job per
    (robot, height) builds just its entries; ``library.shard`` of ``library.shards`` keeps
    every ``shards``-th entry from the ``shard``-th, one cluster job each.
    """
    plan = [(Morphology.preset(group.robot), float(h), int(s), None)
            for group in cfg.library.entries for h in group.heights for s in group.seeds]
    if cfg.library.get("sampled") is not None:
        plan += [(*entry, None) for entry in
                 sampled_plan(OmegaConf.to_container(cfg.library.sampled, resolve=True))]
    if cfg.library.get("adapted") is not None:
        plan += adapted_plan(OmegaConf.to_container(cfg.library.adapted, resolve=True),
                             BehaviorLibrary.load(cfg.library.adapted_from))
    only_robot, only_height = cfg.library.only_robot, cfg.library.only_height
    plan = [(robot, h, s, warm) for robot, h, s, warm in plan
            if (only_robot is None or robot.name == only_robot)
            and (only_height is None or abs(h - only_height) < 1e-9)]
    shards, shard = cfg.library.get("shards", 1), cfg.library.get("shard", 0)
    if not (isinstance(shards, int) and shards >= 1 and isinstance(shard, int)
            and 0 <= shard < shards):
        raise ValueError(f"library.shard={shard}, library.shards={shards}: need "
                         f"0 <= shard < shards")
    return plan[shard::shards]


@contextlib.contextmanager
def locked(path: Path):
    """An exclusive lock beside ``path``: concurrent jobs add to one library file in turn."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path.with_suffix(path.suffix + ".lock"), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


log = logging.getLogger("dcgait.build-library")

#: the settings a library's gaits depend on: resuming under others would mix two libraries
RESUMED_SETTINGS = ("sim", "cpg", "terrain", "ga")


def check_resumable(library: BehaviorLibrary, config: dict, path: Path) -> None:
    """Refuse to add entries to a library whose gaits were learned with other settings.

    Raises:
        ValueError: naming the first differing setting and the way out.
    """
    recorded = library.provenance.get("config") or {}
    for section in RESUMED_SETTINGS:
        if section not in recorded:
            continue
        old, new = recorded[section], config.get(section)
        if old != new:
            keys = sorted(k for k in set(old) | set(new or {})
                          if old.get(k) != (new or {}).get(k)) if isinstance(old, dict) else []
            raise ValueError(
                f"library.path={path} holds gaits learned with other {section} settings ("
                + ", ".join(f"{section}.{k}: {old.get(k)!r} there, {(new or {}).get(k)!r} "
                            f"now" for k in keys[:3])
                + "); move the file away to build it anew, or set library.path to another "
                  "file")


@hydra.main(config_path="../conf", config_name="build_library", version_base=None)
@exit_on_user_error
def main(cfg: DictConfig) -> None:
    path = Path(cfg.library.path)
    ga = GAConfig(**OmegaConf.to_container(cfg.ga, resolve=True))
    sim = sim_config(cfg)
    plan = planned_entries(cfg)
    library = BehaviorLibrary.load(path) if path.exists() else BehaviorLibrary()
    if len(library):
        check_resumable(library, OmegaConf.to_container(cfg, resolve=True), path)
    library.provenance = provenance(OmegaConf.to_container(cfg, resolve=True))
    todo = [e for e in plan if example_id(e[0].name, e[1], e[2]) not in library.ids()]
    log.info(f"library {path}: {len(plan) - len(todo)} of {len(plan)} entries done")
    checkpoints = Path(cfg.library.checkpoint_dir)
    # a GA checkpoint belongs to the settings its gaits depend on: two builds never collide
    settings = hashlib.sha256(json.dumps(
        {k: OmegaConf.to_container(cfg[k], resolve=True) for k in RESUMED_SETTINGS},
        sort_keys=True, default=str).encode()).hexdigest()[:12]
    honest = int(cfg.library.get("honest_rollouts", 0))
    with evaluator(cfg, sim) as ev:
        for robot, height, seed, warm in tqdm(todo, desc="library entries"):
            key = example_id(robot.name, height, seed)
            example = learn_example(
                robot, terrain(cfg, obstacle_height=height), ga, seed, ev,
                behavior=cfg.library.behavior, checkpoint=checkpoints / f"{key}_{settings}.pt",
                log_dir=checkpoints / "tensorboard" / key,
                provenance=provenance(OmegaConf.to_container(cfg, resolve=True), seed),
                warm_start=warm, confirm_rollouts=cfg.library.get("confirm_rollouts", 0),
                honest_rollouts=honest)
            with locked(path):  # re-read: a parallel job may have added entries meanwhile
                library = BehaviorLibrary.load(path) if path.exists() else library
                library.provenance = provenance(OmegaConf.to_container(cfg, resolve=True))
                library.add(example)
                library.save(path)
            tqdm.write(f"{key}: reward {example.reward:.3f}")
        if honest:
            library = relabel(library, path, cfg, ev, honest)
    log.info(f"library {path}: {len(library)} entries")


def relabel(library: BehaviorLibrary, path: Path, cfg: DictConfig, ev, rollouts: int
            ) -> BehaviorLibrary:
    """Judge every entry not yet judged on ``rollouts`` seeds of its own
    (:func:`dcgait.plans.honest_reward`), saving after each one (resumable)."""
    todo = [ex.id for ex in library if ex.ga.get("honest", {}).get("rollouts") != rollouts]
    if todo:
        log.info(f"library {path}: {len(todo)} entries judged on {rollouts} seeds of their own")
    for key in tqdm(todo, desc="honest rewards"):
        with locked(path):
            library = BehaviorLibrary.load(path)
            ex = next(e for e in library if e.id == key)
            judged = honest_reward(ex, ev, terrain(cfg, obstacle_height=ex.obstacle_height),
                                   rollouts)
            # in place: a study indexes the library's gaits by their order
            library.examples = [judged if e.id == key else e for e in library.examples]
            library.provenance = {**library.provenance, "honest_rewards": provenance(
                OmegaConf.to_container(cfg, resolve=True))}
            library.save(path)
    return library


if __name__ == "__main__":
    main()
