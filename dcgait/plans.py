"""How the behavior library is built: the GA run behind each entry, and which entries.

:func:`learn_example` runs the steady-state GA for one (robot, terrain, behavior) and wraps its
best gait as a :class:`~dcgait.library.Example`; :func:`sampled_plan` and :func:`adapted_plan`
say which entries the expanded and adapted libraries hold (sampled robots and heights; the
presets with a seeded failed joint, warm-started from the intact robot's gait). The seed
helpers keep every GA's rollout seeds apart from each other's and from the studies'.
"""

from __future__ import annotations

import functools
from dataclasses import replace
from pathlib import Path

import torch

from ._checks import is_int
from .evaluators import Evaluator
from .ga import GAConfig, RolloutFitness, SteadyStateGA
from .library import BEHAVIORS, BehaviorLibrary, Example, _is_number, example_id
from .robot import LINKS, PRESETS, SYMMETRIES, JointFault, Morphology, sample_morphology
from .sim import MAX_OBSTACLE_HEIGHT, Terrain

__all__ = ["adapted_plan", "confirmation_seeds", "ga_rollout_seeds", "honest_reward",
           "honest_seeds", "learn_example", "resampled_seeds", "sampled_plan"]


def ga_rollout_seeds(seed: int, rollouts: int) -> list[int]:
    """Rollout seeds of the GA run with seed ``seed``: ``100 * seed + r``.

    Experiments evaluate with seeds from 1,000,000 up, which no GA run trains on.
    """
    return [100 * int(seed) + r for r in range(rollouts)]


def resampled_seeds(seed: int, rollouts: int, step: int) -> list[int]:
    """Rollout seeds of step ``step`` of a resampled GA run (``ga.reevaluate``) with seed
    ``seed``: ``10,000,000 + 10,000 * seed + rollouts * step + r``, apart from every other
    seed range here and from the experiments' (1,000,000 up)."""
    first = 10_000_000 + 10_000 * int(seed) + int(rollouts) * int(step)
    return list(range(first, first + int(rollouts)))


def confirmation_seeds(seed: int, rollouts: int) -> list[int]:
    """Fresh seeds that confirm a warm-started run's result: ``100 * seed + 50 + r``, apart
    from the GA's own (:func:`ga_rollout_seeds`, ``r < 50``)."""
    if not 0 <= rollouts <= 50:
        raise ValueError(f"confirm_rollouts={rollouts}: expected 0..50")
    return [100 * int(seed) + 50 + r for r in range(rollouts)]


def honest_seeds(seed: int, rollouts: int) -> list[int]:
    """Seeds that judge an entry's kept gait after every choice was made:
    ``40,000,000 + 100 * seed + r``, apart from the GA's, the re-selection's and the
    confirmation's seeds (which chose the gait) and from the studies' (1,000,000 up)."""
    if not 1 <= rollouts <= 100:
        raise ValueError(f"library.honest_rollouts={rollouts}: expected 1..100")
    return [40_000_000 + 100 * int(seed) + r for r in range(rollouts)]


def honest_reward(example: Example, evaluator: Evaluator, terrain: Terrain,
                  rollouts: int) -> Example:
    """``example`` with its ``reward`` the median of its gait over ``rollouts`` seeds no
    choice saw (:func:`honest_seeds`), and the figure it replaces kept in ``ga["honest"]``.

    The GA's re-selection keeps the best of several candidates by their median on the same
    seeds, so that median overstates the kept gait (by about +0.1 on the paper's library);
    a user reads ``reward`` as how well the gait walks, so it must come from seeds of its own.
    """
    seeds = honest_seeds(example.seed, rollouts)
    median = float(RolloutFitness(evaluator, example.morphology, terrain, seeds)(
        example.params_tensor()[None])[0])
    previous = example.ga.get("honest", {}).get("selection_reward", example.reward)
    record = {**example.ga, "honest": {"rollouts": int(rollouts), "first_seed": seeds[0],
                                       "selection_reward": previous}}
    return replace(example, reward=median, ga=record)


def learn_example(morphology: Morphology, terrain: Terrain, ga: GAConfig, seed: int,
                  evaluator: Evaluator, behavior: str = "walk",
                  checkpoint: Path | str | None = None, log_dir: Path | str | None = None,
                  provenance: dict | None = None, progress: bool = True,
                  warm_start: Example | None = None, confirm_rollouts: int = 0,
                  honest_rollouts: int = 0) -> Example:
    """Run the GA for one (robot, terrain, behavior) and wrap its best gait as an Example.

    Resumes from ``checkpoint`` when it exists, so an interrupted entry continues. With
    ``warm_start`` the GA starts from that example's gait and mutants of it (its id is kept
    in the example's ``ga`` record as ``warm_start``).

    With ``ga.reevaluate`` the GA's fitness is resampled (:class:`dcgait.ga.SteadyStateGA`),
    each step on its own seeds (:func:`resampled_seeds`), and the record's ``training_fitness``
    is the kept gait's median over every rollout the GA gave it.

    With ``ga.reselect`` = k, the entry's gait is chosen at the end among the k fittest of
    the final population by their median over ``ga.reselect_rollouts`` seeds the GA never
    trained on (:func:`confirmation_seeds`), and that median is the example's reward: the
    GA's own fitness is the best of hundreds of candidates on the same few rollouts, an
    optimistic estimate. The record's ``reselected`` holds every candidate's training fitness
    and fresh median.

    With ``confirm_rollouts`` (a warm start only), the GA's best and the warm start are
    rolled out again on that many fresh seeds (:func:`confirmation_seeds`) and the better of
    the two is kept, its confirmation median as the reward: the GA picks its best on 2
    rollouts, so about half of its small gains over a good gait are luck (measured on the
    adaptation library: median gain on fresh seeds ~0), and a library of lucky mutations
    teaches the model noise. The record's ``confirmed`` holds both medians.

    With ``honest_rollouts``, the kept gait's reward is its median on that many seeds no
    choice saw (:func:`honest_reward`).
    """
    if behavior not in BEHAVIORS:
        raise ValueError(f"behavior={behavior!r}: choose one of {list(BEHAVIORS)}")
    step_seeds = functools.partial(resampled_seeds, seed, ga.rollouts) if ga.reevaluate else None
    fitness = RolloutFitness(evaluator, morphology, terrain, ga_rollout_seeds(seed, ga.rollouts),
                             step_seeds)
    initial = None if warm_start is None else warm_start.params_tensor()[None]
    search = SteadyStateGA(fitness, ga, seed=seed, checkpoint=checkpoint, log_dir=log_dir,
                           initial=initial)
    best, score = search.run(progress=progress)
    record = ga.to_dict() | ({} if warm_start is None else {"warm_start": warm_start.id})
    record["training_fitness"] = score
    if ga.reselect:
        leaders, trained = search.leaders(ga.reselect)
        again = RolloutFitness(evaluator, morphology, terrain,
                               confirmation_seeds(seed, ga.reselect_rollouts))
        fresh = again(leaders)
        pick = int(torch.argmax(fresh))
        record["reselected"] = {"training_fitness": trained.tolist(), "fresh": fresh.tolist(),
                                "training_rollouts": search.rollout_counts(ga.reselect),
                                "kept": pick}
        record["training_fitness"] = float(trained[pick])
        best, score = leaders[pick], float(fresh[pick])
    if warm_start is not None and confirm_rollouts:
        used = ga.reselect_rollouts if ga.reselect else 0  # the seeds after the re-selection's
        again = RolloutFitness(evaluator, morphology, terrain,
                               confirmation_seeds(seed, used + confirm_rollouts)[used:])
        before, after = again(torch.stack([warm_start.params_tensor(), best])).tolist()
        kept = "adapted" if after > before else "warm_start"
        record["confirmed"] = {"rollouts": int(confirm_rollouts), "warm_start": before,
                               "adapted": after, "kept": kept}
        best, score = (best, after) if kept == "adapted" else (warm_start.params_tensor(),
                                                               before)
    example = Example(example_id(morphology.name, terrain.obstacle_height, seed), behavior,
                      terrain.to_dict(), morphology, tuple(best.tolist()), score,
                      record, int(seed), provenance or {})
    return honest_reward(example, evaluator, terrain, honest_rollouts) if honest_rollouts \
        else example


def sampled_plan(config: dict) -> list[tuple[Morphology, float, int]]:
    """The sampled part of a library plan: (robot, obstacle height, GA seed) per entry.

    Draws, from ``config["seed"]`` alone, ``robots`` intact robots (symmetries in turn from
    ``symmetries``, lengths uniform in ``ranges``) at ``heights_per_robot`` distinct heights
    each, then ``damaged`` robots with one failed joint at one height each: every other one a
    preset from ``damaged_presets``, the rest fresh samples; the fault is on a uniform leg and
    joint, locked with probability ``locked`` at an angle uniform in ``locked_range[joint]``,
    weak otherwise with a torque fraction uniform in ``torque_range``. Angles and fractions
    are rounded to 0.01. Robots are named ``s000, s001, ...`` and ``d000, ...``; GA seeds
    are the entries' positions in the plan. See ``conf/library/expanded.yaml``.

    Raises:
        ValueError: one line naming the ``library.sampled`` key that is wrong.
    """
    cfg = _check_sampled(config)
    gen = torch.Generator().manual_seed(cfg["seed"])
    heights = [float(h) for h in cfg["heights"]]
    plan: list[tuple[Morphology, float]] = []
    for i in range(cfg["robots"]):
        symmetry = cfg["symmetries"][i % len(cfg["symmetries"])]
        robot = sample_morphology(f"s{i:03d}", gen, cfg["ranges"], symmetry)
        picks = torch.randperm(len(heights), generator=gen)[:cfg["heights_per_robot"]]
        plan += [(robot, heights[k]) for k in sorted(picks.tolist())]
    presets = cfg["damaged_presets"]
    for i in range(cfg["damaged"]):
        name = f"d{i:03d}"
        if presets and i % 2 == 0:
            base = PRESETS[presets[(i // 2) % len(presets)]]
        else:
            symmetry = cfg["symmetries"][i % len(cfg["symmetries"])]
            base = sample_morphology(name, gen, cfg["ranges"], symmetry)
        fault = _draw_fault(gen, cfg)
        height = heights[int(torch.randint(0, len(heights), (1,), generator=gen))]
        plan.append((base.with_faults([fault], name), height))
    return [(robot, height, seed) for seed, (robot, height) in enumerate(plan)]


def _draw_fault(gen: torch.Generator, cfg: dict) -> JointFault:
    """One failed joint: a uniform leg and joint, locked with probability ``cfg["locked"]`` at
    an angle uniform in ``locked_range[joint]``, else weak with a fraction uniform in
    ``torque_range``; rounded to 0.01."""
    leg, joint = (int(v) for v in torch.randint(0, 6, (2,), generator=gen))
    joint = LINKS[joint % 3]
    u, pick = torch.rand(2, generator=gen, dtype=torch.float64).tolist()
    if pick < cfg["locked"]:
        lo, hi = cfg["locked_range"][joint]
        return JointFault(leg, joint, locked=round(lo + u * (hi - lo), 2))
    lo, hi = cfg["torque_range"]
    return JointFault(leg, joint, torque=round(lo + u * (hi - lo), 2))


def adapted_plan(config: dict, base: BehaviorLibrary,
                 ) -> list[tuple[Morphology, float, int, Example]]:
    """Damage adaptation entries: (damaged robot, obstacle height, GA seed, warm start).

    For every preset of ``config["presets"]`` and height of ``config["heights"]``,
    ``faults_per_cell`` robots with one failed joint each (drawn as in :func:`sampled_plan`,
    from ``config["seed"]`` alone), each learned by a GA that starts from the intact
    preset's gait at that height — the best-rewarded example of ``base`` (the paper's
    library). This is how a robot adapts in practice: from the gait it walked with before
    the damage, not from scratch, so the examples tell the factor graph how a failed joint
    moves a good gait. Robots are named ``a000, a001, ...``; GA seeds are ``first_seed``
    plus the entry's position. See ``conf/library/adapted.yaml``.

    Raises:
        ValueError: one line naming the ``library.adapted`` key that is wrong, or the
            preset and height the base library has no gait for.
    """
    where = "library.adapted"
    keys = {"seed", "presets", "heights", "faults_per_cell", "first_seed", "locked",
            "locked_range", "torque_range"}
    if not isinstance(config, dict) or set(config) != keys:
        got = sorted(config) if isinstance(config, dict) else config
        raise ValueError(f"{where}: expected keys {sorted(keys)}, got {got}")
    for key, least in (("seed", 0), ("faults_per_cell", 1), ("first_seed", 0)):
        v = config[key]
        if not is_int(v) or v < least:
            raise ValueError(f"{where}.{key}: {v!r} must be an integer >= {least}")
    presets = list(config["presets"])
    if not presets or set(presets) - set(PRESETS):
        raise ValueError(f"{where}.presets: {presets!r} must be presets from {sorted(PRESETS)}")
    _check_heights(config["heights"], where)
    _check_fault_draws(config, where)
    gen = torch.Generator().manual_seed(config["seed"])
    plan = []
    for preset in config["presets"]:
        for height in (float(h) for h in config["heights"]):
            gaits = base.select(preset, height)
            if not gaits:
                raise ValueError(f"{where}: the base library has no {preset} gait at "
                                 f"{height} m to adapt from; build it or drop the height")
            warm = max(gaits, key=lambda ex: ex.reward)
            for _ in range(config["faults_per_cell"]):
                name = f"a{len(plan):03d}"
                robot = PRESETS[preset].with_faults([_draw_fault(gen, config)], name)
                plan.append((robot, height, config["first_seed"] + len(plan), warm))
    return plan


_SAMPLED_KEYS = {"seed", "robots", "heights_per_robot", "damaged", "heights", "ranges",
                 "symmetries", "damaged_presets", "locked", "locked_range", "torque_range"}


def _check_sampled(config: dict) -> dict:
    where = "library.sampled"
    if not isinstance(config, dict) or set(config) != _SAMPLED_KEYS:
        got = sorted(config) if isinstance(config, dict) else config
        raise ValueError(f"{where}: expected keys {sorted(_SAMPLED_KEYS)}, got {got}")
    for key in ("seed", "robots", "heights_per_robot", "damaged"):
        v = config[key]
        if not is_int(v) or v < 0:
            raise ValueError(f"{where}.{key}: {v!r} must be an integer >= 0")
    heights = _check_heights(config["heights"], where)
    if not 1 <= config["heights_per_robot"] <= len(heights):
        raise ValueError(f"{where}.heights_per_robot: {config['heights_per_robot']} must be in "
                         f"[1, {len(heights)}] (the number of heights)")
    symmetries = list(config["symmetries"])
    if not symmetries or set(symmetries) - set(SYMMETRIES):
        raise ValueError(f"{where}.symmetries: {symmetries!r} must be from {list(SYMMETRIES)}")
    _check_link_ranges(config["ranges"], f"{where}.ranges")
    _check_fault_draws(config, where)
    unknown = set(config["damaged_presets"]) - set(PRESETS)
    if unknown:
        raise ValueError(f"{where}.damaged_presets: {sorted(unknown)} are not presets; "
                         f"choose from {sorted(PRESETS)}")
    # lengths and angles are checked where they are used (Morphology, JointFault)
    return {**config, "ranges": {k: tuple(v) for k, v in config["ranges"].items()},
            "damaged_presets": list(config["damaged_presets"]), "symmetries": symmetries}


def _check_heights(heights, where: str) -> list:
    heights = list(heights)
    if not heights or any(not _is_number(h) or not 0 <= h <= MAX_OBSTACLE_HEIGHT
                          for h in heights) or len(set(heights)) != len(heights):
        raise ValueError(f"{where}.heights: {heights!r} must be distinct metres in "
                         f"[0, {MAX_OBSTACLE_HEIGHT}]")
    return heights


def _check_link_ranges(table, where: str) -> None:
    if not isinstance(table, dict) or set(table) != set(LINKS):
        raise ValueError(f"{where}: expected a [lo, hi] for each of {list(LINKS)}")
    for link, bounds in table.items():
        if len(bounds) != 2 or not all(_is_number(b) for b in bounds) or bounds[0] > bounds[1]:
            raise ValueError(f"{where}.{link}: {bounds!r} is not a [lo, hi] range")


def _check_fault_draws(config: dict, where: str) -> None:
    """The keys :func:`_draw_fault` reads: ``locked_range``, ``torque_range``, ``locked``."""
    _check_link_ranges(config["locked_range"], f"{where}.locked_range")
    bounds = list(config["torque_range"])
    if len(bounds) != 2 or not all(_is_number(b) for b in bounds) or not \
            0 < bounds[0] <= bounds[1] < 1:
        raise ValueError(f"{where}.torque_range: {bounds!r} must be [lo, hi] within (0, 1)")
    if not _is_number(config["locked"]) or not 0 <= config["locked"] <= 1:
        raise ValueError(f"{where}.locked: {config['locked']!r} must be a probability")
