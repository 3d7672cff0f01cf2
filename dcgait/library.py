"""The offline behavior library: gaits the GA found, one example per (robot, terrain, behavior).

The file format is JSON, versioned::

    {"format": "dcgait.behavior_library", "version": 1,
     "provenance": {...},                     # who wrote the file: config, git revision, date
     "examples": [{"id": ..., "behavior": "walk",
                   "terrain": {"obstacle_height": 0.03, ...},
                   "morphology": {"name": ..., "coxa": [6], "femur": [6], "tibia": [6],
                                  "faults": [...]},   # only for a damaged robot
                   "params": [48 floats], "reward": float,
                   "ga": {...}, "seed": int, "provenance": {...}}, ...]}

Loading validates every field and names the entry and the field of the first problem, so a
hand-edited or truncated file fails with one line instead of deep inside training.
"""

from __future__ import annotations

import functools
import inspect
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import torch

from ._io import atomic_write_text
from .cpg import CPG, PARAM_RANGES, param_kinds, param_names
from .evaluators import Evaluator
from .ga import GAConfig, RolloutFitness, SteadyStateGA
from .robot import LINKS, PRESETS, SYMMETRIES, JointFault, Morphology, sample_morphology
from .sim import MAX_OBSTACLE_HEIGHT, Terrain

FORMAT = "dcgait.behavior_library"
VERSION = 1
BEHAVIORS: tuple[str, ...] = ("walk",)

DEFAULT_LIBRARY = Path(__file__).resolve().parent / "data" / "library.json"
#: Sampled and damaged robots (conf/library/expanded.yaml), beside the paper's library.
EXPANDED_LIBRARY = Path(__file__).resolve().parent / "data" / "library_expanded.json"
#: The paper's robots with failed joints, warm-started from their intact gaits
#: (conf/library/adapted.yaml).
ADAPTED_LIBRARY = Path(__file__).resolve().parent / "data" / "library_adapted.json"

_EXAMPLE_FIELDS = {"id", "behavior", "terrain", "morphology", "params", "reward", "ga", "seed",
                   "provenance"}


class LibraryError(ValueError):
    """A behavior library file or entry that does not validate."""


@dataclass(frozen=True)
class Example:
    """One learned gait: the GA's best CPG parameters for a robot on a terrain.

    Attributes:
        id: unique key, e.g. ``normal_h0.030_s3``.
        behavior: the task, one of :data:`BEHAVIORS`.
        terrain: terrain settings; ``obstacle_height`` (metres) is the one the model sees.
        morphology: the robot.
        params: the 48 CPG parameters (leg by leg ``a_i, b_i, K[i, 0..5]``).
        reward: median eq.-4 reward of ``params``: over the fresh re-selection rollouts when
            the GA re-selected (``ga["reselected"]``), else the GA's fitness.
        ga: the GA settings that produced it, its ``training_fitness`` and any re-selection.
        seed: the GA's seed.
        provenance: config, git revision and date of the run.
    """

    id: str
    behavior: str
    terrain: dict
    morphology: Morphology
    params: tuple[float, ...]
    reward: float
    ga: dict = field(default_factory=dict)
    seed: int = 0
    provenance: dict = field(default_factory=dict)

    @property
    def obstacle_height(self) -> float:
        return float(self.terrain["obstacle_height"])

    def params_tensor(self, dtype: torch.dtype = torch.float64) -> torch.Tensor:
        """The parameters, ``48``."""
        return torch.tensor(self.params, dtype=dtype)

    def to_dict(self) -> dict:
        return {"id": self.id, "behavior": self.behavior, "terrain": dict(self.terrain),
                "morphology": self.morphology.to_dict(), "params": list(self.params),
                "reward": self.reward, "ga": self.ga, "seed": self.seed,
                "provenance": self.provenance}

    @classmethod
    def from_dict(cls, entry: dict, where: str = "example") -> Example:
        """Validate and build; errors name ``where`` and the field."""
        if not isinstance(entry, dict):
            raise LibraryError(f"{where}: expected an object, got {type(entry).__name__}")
        unknown = set(entry) - _EXAMPLE_FIELDS
        missing = {"id", "behavior", "terrain", "morphology", "params", "reward"} - set(entry)
        if unknown:
            raise LibraryError(f"{where}: unknown field(s) {sorted(unknown)}")
        if missing:
            raise LibraryError(f"{where}: missing field(s) {sorted(missing)}")
        if not isinstance(entry["id"], str) or not entry["id"]:
            raise LibraryError(f"{where}.id: expected a non-empty string")
        where = f"{where} ({entry['id']})"
        if entry["behavior"] not in BEHAVIORS:
            raise LibraryError(f"{where}.behavior: {entry['behavior']!r} is not one of "
                               f"{list(BEHAVIORS)}")
        terrain = entry["terrain"]
        height = terrain.get("obstacle_height") if isinstance(terrain, dict) else None
        if not _is_number(height) or not 0.0 <= height <= MAX_OBSTACLE_HEIGHT:
            raise LibraryError(f"{where}.terrain.obstacle_height: expected metres in "
                               f"[0, {MAX_OBSTACLE_HEIGHT}], got {height!r}")
        morph = entry["morphology"]
        if not isinstance(morph, dict) or not (
                {"name", "coxa", "femur", "tibia"} <= set(morph) <= {"name", "coxa", "femur",
                                                                     "tibia", "faults"}):
            raise LibraryError(f"{where}.morphology: expected name, coxa, femur, tibia "
                               f"(and optionally faults)")
        try:
            morphology = Morphology(**morph)
        except ValueError as e:
            raise LibraryError(f"{where}.morphology: {e}") from None
        params = entry["params"]
        if not isinstance(params, list) or len(params) != 48:
            raise LibraryError(f"{where}.params: expected a list of 48 numbers")
        kinds, names = param_kinds(), param_names()
        ranges = list(PARAM_RANGES.values())
        for j, v in enumerate(params):
            lo, hi = ranges[kinds[j]]
            if not _is_number(v) or not lo <= v <= hi:
                raise LibraryError(f"{where}.params[{j}] ({names[j]}): {v!r} is not a number in "
                                   f"[{lo}, {hi}]")
        if not _is_number(entry["reward"]):
            raise LibraryError(f"{where}.reward: expected a finite number")
        seed = entry.get("seed", 0)
        if not isinstance(seed, int) or isinstance(seed, bool):
            raise LibraryError(f"{where}.seed: expected an integer")
        for key in ("ga", "provenance"):
            if not isinstance(entry.get(key, {}), dict):
                raise LibraryError(f"{where}.{key}: expected an object")
        # phase_noise: a terrain key of older library files that no rollout reads
        terrain = {k: v for k, v in terrain.items() if k != "phase_noise"}
        return cls(entry["id"], entry["behavior"], dict(terrain), morphology,
                   tuple(float(v) for v in params), float(entry["reward"]),
                   entry.get("ga", {}), seed, entry.get("provenance", {}))


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


@dataclass
class BehaviorLibrary:
    """An ordered collection of :class:`Example` with file-level provenance."""

    examples: list[Example] = field(default_factory=list)
    provenance: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.examples)

    def __iter__(self):
        return iter(self.examples)

    def __getitem__(self, key: int | str) -> Example:
        if isinstance(key, str):
            for ex in self.examples:
                if ex.id == key:
                    return ex
            raise KeyError(f"no example with id {key!r}")
        return self.examples[key]

    def ids(self) -> list[str]:
        return [ex.id for ex in self.examples]

    def add(self, example: Example) -> None:
        """Append, or replace the example with the same id."""
        self.examples = [ex for ex in self.examples if ex.id != example.id] + [example]

    def select(self, robot: str | None = None, obstacle_height: float | None = None,
               ) -> list[Example]:
        """Examples of a robot (morphology name) and/or an obstacle height (to 1e-9 m)."""
        return [ex for ex in self.examples
                if (robot is None or ex.morphology.name == robot)
                and (obstacle_height is None or abs(ex.obstacle_height - obstacle_height) < 1e-9)]

    def to_dict(self) -> dict:
        return {"format": FORMAT, "version": VERSION, "provenance": self.provenance,
                "examples": [ex.to_dict() for ex in self.examples]}

    def save(self, path: Path | str) -> Path:
        """Write atomically (temp file in the same folder, then rename)."""
        path = Path(path)
        atomic_write_text(path, json.dumps(self.to_dict(), indent=1) + "\n")
        return path

    @classmethod
    def from_dict(cls, doc: dict, source: str = "library") -> BehaviorLibrary:
        if not isinstance(doc, dict) or doc.get("format") != FORMAT:
            raise LibraryError(f"{source}: not a dcgait behavior library (format must be "
                               f"{FORMAT!r})")
        if doc.get("version") != VERSION:
            raise LibraryError(f"{source}: version {doc.get('version')!r} is not supported "
                               f"(this dcgait reads version {VERSION})")
        entries = doc.get("examples")
        if not isinstance(entries, list):
            raise LibraryError(f"{source}: 'examples' must be a list")
        examples = [Example.from_dict(e, f"{source}: examples[{i}]") for i, e in
                    enumerate(entries)]
        ids = [ex.id for ex in examples]
        dup = sorted({i for i in ids if ids.count(i) > 1})
        if dup:
            raise LibraryError(f"{source}: duplicate example id(s) {dup}")
        return cls(examples, doc.get("provenance", {}))

    @classmethod
    def load(cls, path: Path | str = DEFAULT_LIBRARY) -> BehaviorLibrary:
        """Read and validate; raises :class:`LibraryError` with one line on any problem."""
        path = Path(path)
        if not path.is_file():
            raise LibraryError(f"library {path}: no such file (build one with "
                               f"scripts/build_library.py)")
        try:
            doc = json.loads(path.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as e:
            raise LibraryError(f"library {path}: not valid JSON ({e})") from None
        return cls.from_dict(doc, source=f"library {path.name}")


def cpg_mismatch(library: BehaviorLibrary) -> str | None:
    """Why ``library``'s gaits were found with other CPG constants than the defaults of
    :class:`dcgait.cpg.CPG` (the same 48 numbers then make another gait), or None."""
    recorded = (library.provenance.get("config") or {}).get("cpg")
    current = {name: p.default for name, p in inspect.signature(CPG).parameters.items()}
    if not isinstance(recorded, dict) or recorded == current:
        return None
    return f"its gaits were found with the CPG constants {recorded}, not the current {current}"


def load_libraries(paths: list[Path | str]) -> BehaviorLibrary:
    """The examples of every library file in turn, as one library; the first file's
    provenance (which records the GA and simulator the gaits were learned with) is its.

    Raises:
        LibraryError: a file that does not validate, or an id in two files.
    """
    if not paths:
        raise LibraryError("libraries: no library file given")
    merged = BehaviorLibrary.load(paths[0])
    for path in paths[1:]:
        extra = BehaviorLibrary.load(path)
        clash = sorted(set(merged.ids()) & set(extra.ids()))
        if clash:
            raise LibraryError(f"library {Path(path).name}: example id(s) {clash[:3]} are "
                               f"already in another library file; give each file once")
        merged.examples += extra.examples
    return merged


def example_id(robot: str, obstacle_height: float, seed: int) -> str:
    """The library key of a GA run, e.g. ``normal_h0.030_s1``."""
    return f"{robot}_h{obstacle_height:.3f}_s{seed}"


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


def learn_example(morphology: Morphology, terrain: Terrain, ga: GAConfig, seed: int,
                  evaluator: Evaluator, behavior: str = "walk",
                  checkpoint: Path | str | None = None, log_dir: Path | str | None = None,
                  provenance: dict | None = None, progress: bool = True,
                  warm_start: Example | None = None, confirm_rollouts: int = 0) -> Example:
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
    return Example(example_id(morphology.name, terrain.obstacle_height, seed), behavior,
                   terrain.to_dict(), morphology, tuple(best.tolist()), score,
                   record, int(seed), provenance or {})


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
        if isinstance(v, bool) or not isinstance(v, int) or v < least:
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
        if isinstance(v, bool) or not isinstance(v, int) or v < 0:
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
