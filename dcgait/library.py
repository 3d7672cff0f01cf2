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

import inspect
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import torch

from ._io import atomic_write_text
from .cpg import CPG, NUM_PARAMS, PARAM_RANGES, param_kinds, param_names
from .robot import Morphology
from .sim import MAX_OBSTACLE_HEIGHT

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
        reward: median eq.-4 reward of ``params`` on seeds no choice saw when the entry
            was judged after its GA (``ga["honest"]``, which keeps the figure it replaced),
            else over the re-selection rollouts that chose it (``ga["reselected"]``,
            optimistic), else the GA's fitness.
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
        if not isinstance(params, list) or len(params) != NUM_PARAMS:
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
                               f"dcgait build-library)")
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
