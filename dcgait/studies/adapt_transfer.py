"""The adaptation study on robots and terrains no library holds: unseen robots and new heights.

Cells are robots drawn from the expanded library's distribution (``ranges``, symmetries in
turn; none in any library) at each of ``heights``, and optionally presets at heights their
library lacks (``new_heights``). Every arm of :class:`~dcgait.studies.adapt.AdaptStudy` runs
as there, with two changes that follow from there being no robot before the trials:

* the *reference* of a cell is the GA from scratch on that robot and terrain with the
  library's budget (``ga``, seed ``ga_seed`` + cell index, checkpointed in ``out/ga``), its
  gait judged on the cell's fresh seeds; a cell's fraction is an arm's fresh median over the
  reference's;
* the gait the robot starts from (CMA-ES's start, the ``nearest`` arm) is the nearest
  library context's gait (:func:`dcgait.baselines.nearest_examples`).

The map priors (IT&E, the learned prior's candidates) use the map of the preset whose link
lengths are nearest to the robot's; the learned reward model is told the robot's own context.
dcgait's design is chosen on the cells of ``validation_robots`` more robots, drawn the same way
with their own seed (``validation_seed``, named ``v00, v01, ...``) and indexed after every test
cell, so adding them moves no test cell's seeds. They run dcgait's designs only, with no GA
reference: a design is scored by its fresh medians, and the GA's budget there would tell the
choice nothing.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import torch

from .._checks import is_count, is_number
from ..adapt import RetrievalPrior
from ..ga import GAConfig
from ..plans import learn_example
from ..robot import PRESETS, SYMMETRIES, Morphology, nearest_preset, sample_morphology
from ..sim import MAX_OBSTACLE_HEIGHT
from .adapt import AdaptStudy, Cell
from .adapt_config import AdaptStudyConfig

__all__ = ["TransferStudy", "TransferStudyConfig", "robot_lengths"]

KINDS = ("unseen robot", "new height")


@dataclass
class TransferStudyConfig(AdaptStudyConfig):
    """:class:`~dcgait.studies.adapt.AdaptStudyConfig` for robots no library holds; the
    damage keys (``damage_set``, ``conditions``, ``validation``) are unused, ``robots`` are the
    presets whose maps serve the unseen robots.

    Attributes:
        unseen_robots: robots drawn, named ``u00, u01, ...``.
        unseen_seed: the seed of their draw.
        heights: the obstacle heights (metres) every unseen robot is a cell at.
        ranges: per link, the uniform range of its length (metres).
        symmetries: how the legs share lengths, drawn in turn (:data:`dcgait.robot.SYMMETRIES`).
        new_heights: preset -> obstacle heights its library lacks, each a cell.
        validation_robots: robots (at every height of ``heights``) whose cells choose
            dcgait's design, drawn with ``validation_seed``.
        validation_seed: the seed of their draw.
        ga: the GA of the reference (:class:`dcgait.ga.GAConfig` fields).
        ga_seed: the reference GA's seed is this + the cell's index.
    """

    unseen_robots: int = 4
    unseen_seed: int = 7
    heights: list = field(default_factory=lambda: [0.0, 0.03])
    ranges: dict = field(default_factory=lambda: {"coxa": [0.05, 0.1], "femur": [0.0191, 0.03],
                                                  "tibia": [0.1206, 0.24]})
    symmetries: list = field(default_factory=lambda: list(SYMMETRIES))
    new_heights: dict = field(default_factory=dict)
    validation_robots: int = 0
    validation_seed: int = 8
    ga: dict = field(default_factory=dict)
    ga_seed: int = 5_000

    @classmethod
    def from_dict(cls, d: dict) -> TransferStudyConfig:
        c = super().from_dict(d)

        def need(key: str, ok: bool, what: str) -> None:
            if not ok:
                raise ValueError(f"adapt_study.{key}={getattr(c, key)!r}: {what}")

        def heights_ok(hs) -> bool:
            return isinstance(hs, list) and all(
                is_number(h, False) and h <= MAX_OBSTACLE_HEIGHT for h in hs)

        for key in ("unseen_robots", "unseen_seed", "validation_robots", "validation_seed",
                    "ga_seed"):
            need(key, is_count(getattr(c, key), 0), "need an integer >= 0")
        need("validation_seed", c.validation_seed != c.unseen_seed or not c.validation_robots,
             "need a seed other than unseen_seed (validation robots are not test robots)")
        need("heights", heights_ok(c.heights) and bool(c.heights),
             f"need a list of obstacle heights in [0, {MAX_OBSTACLE_HEIGHT}] m")
        need("ranges", isinstance(c.ranges, dict) and set(c.ranges) == {
            "coxa", "femur", "tibia"} and all(
            isinstance(v, list) and len(v) == 2 and all(is_number(x, True) for x in v)
            and v[0] <= v[1] for v in c.ranges.values()),
             "need {coxa, femur, tibia: [low, high]} in metres")
        need("symmetries", isinstance(c.symmetries, list) and bool(c.symmetries)
             and set(c.symmetries) <= set(SYMMETRIES), f"need a list of {list(SYMMETRIES)}")
        need("robots", set(c.robots) <= set(PRESETS), f"need presets of {sorted(PRESETS)}")
        need("new_heights", isinstance(c.new_heights, dict) and set(c.new_heights) <= set(
            c.robots) and all(heights_ok(v) for v in c.new_heights.values()),
             "need preset (one of robots) -> a list of obstacle heights")
        try:
            GAConfig(**c.ga)
        except (TypeError, ValueError) as e:
            raise ValueError(f"adapt_study.ga: {e}") from None
        return c


class TransferStudy(AdaptStudy):
    """The study of the module's docstring; the arguments of
    :class:`~dcgait.studies.adapt.AdaptStudy` (``maps``: one per preset of ``robots``)."""

    #: after its seven arms (``nearest`` included)
    DESIGN_SEED_INDEX = 7
    #: the trial counts its claims are made at (the first trial among them)
    CHOICE_TRIALS = (1, 4, 8, 16)

    def __init__(self, config: TransferStudyConfig, *args, **kwargs) -> None:
        self._near: dict[str, tuple[torch.Tensor, str]] = {}
        super().__init__(config, *args, **kwargs)

    def _cells(self) -> list[Cell]:
        c = self.c
        known = {(ex.morphology.identity(), round(ex.obstacle_height, 6))
                 for ex in self.libraries}
        cells: list[Cell] = []

        def add(name, preset, robot, height, split, kind):
            if (robot.identity(), round(height, 6)) in known:
                raise ValueError(f"adapt_study: {name} is in a library, so it is not unseen; "
                                 f"choose another unseen_seed or height")
            cells.append(Cell(len(cells), name, preset, f"h{height:.3f}", robot, split, kind,
                              float(height)))

        def robots(prefix: str, n: int, seed: int, split: str) -> None:
            for robot in drawn_robots(c, prefix, n, seed):
                for h in c.heights:
                    add(f"{robot.name}_h{h:.3f}", nearest_preset(robot, c.robots), robot, h,
                        split, KINDS[0])

        robots("u", c.unseen_robots, c.unseen_seed, "test")
        for preset, heights in c.new_heights.items():
            for h in heights:
                add(f"{preset}_h{h:.3f}", preset, PRESETS[preset], h, "test", KINDS[1])
        robots("v", c.validation_robots, c.validation_seed, "validation")
        if not cells:
            raise ValueError("adapt_study: no cell (unseen_robots is 0 and new_heights empty)")
        return cells

    def _grows(self, key: str, old, new) -> bool:
        """Besides the damage study's growth (more runs or designs): more validation robots
        (their cells come last), and more test robots where no cell comes after theirs (no
        presets at new heights, no validation robots): the draw is sequential, so no cell's
        index or seeds move."""
        if key == "unseen_robots":
            return (isinstance(old, int) and new >= old and not self.c.new_heights
                    and not self.c.validation_robots)
        if key == "validation_robots":
            return isinstance(old, int) and new >= old
        if key == "validation_seed":  # a checkpoint without the key drew no validation robots
            return old is None
        return super()._grows(key, old, new)

    def arms_of(self, cell: Cell) -> list[str]:
        """A validation cell runs dcgait's designs (:meth:`choose_design`) and nothing
        else."""
        return [a for a in self.c.arms if a == "dcgait"] if cell.split == "validation" \
            else list(self.c.arms)

    def _prepare_study(self) -> None:
        """Nothing up front: each cell's GA reference is made before its first arm."""

    def prepare(self, cell: Cell) -> None:
        """A test cell's reference: the GA from scratch, its gait judged on the fresh
        seeds."""
        if cell.name in self.state["references"] or cell.split == "validation":
            return
        started = time.monotonic()
        (self.out / "ga").mkdir(parents=True, exist_ok=True)
        example = learn_example(cell.robot, self.terrain(cell), GAConfig(**self.c.ga),
                                self.c.ga_seed + cell.index, self.ev,
                                checkpoint=self.out / "ga" / f"{cell.name}.pt", progress=False)
        params = example.params_tensor().to(torch.float64)
        key = self.judge(cell.name, cell.robot, params, self.terrain(cell))
        ref = {"label": "GA from scratch", "gait": key, "ga_reward": float(example.reward),
               "fresh_median": self.median(cell.name, key),
               "seconds": time.monotonic() - started}
        self.state["references"][cell.name] = ref
        self.state["seconds"] += ref["seconds"]
        self._save()
        self.log(f"{cell.name}: GA reference (GA's reward {ref['ga_reward']:.3f}), fresh "
                 f"median {ref['fresh_median']:.3f} ({ref['seconds']:.0f} s)")

    def start_gait(self, cell: Cell) -> tuple[torch.Tensor, str]:
        """The nearest library context's gait."""
        if cell.name not in self._near:
            prior = RetrievalPrior.from_library(self.libraries, self.spec, cell.robot,
                                                cell.height, 1, self.behavior).candidates()
            self._near[cell.name] = (prior.params[0].to(torch.float64),
                                     f"nearest {prior.labels[0]}")
        return self._near[cell.name]

    def _reference_rows(self, seeds: list[int]) -> list[dict]:
        rows = []
        for cell in self.cells:
            ref = self.state["references"].get(cell.name)
            if ref is None:
                continue
            j = self.state["judged"][f"{cell.name}|{ref['gait']}"]
            for s, r, y in zip(seeds, j["reward"], j["y_dist"]):
                rows.append({"method": "ga_reference", "robot": cell.name,
                             "preset": cell.preset, "condition": cell.condition,
                             "kind": cell.kind, "split": cell.split, "height": cell.height,
                             "phase": "fresh", "chosen": True, "run": 0, "trials": 0,
                             "used": 0, "gait": ref["gait"], "label": ref["label"],
                             "seed": s, "reward": r, "y_dist": y})
        return rows

    def write(self) -> dict:
        from .adapt_transfer_report import write_transfer_report

        return self._write(write_transfer_report)


def drawn_robots(c: TransferStudyConfig, prefix: str = "u", n: int | None = None,
                 seed: int | None = None) -> list[Morphology]:
    """The study's unseen robots (``u00``, ...; with ``prefix`` ``v``, ``n`` and ``seed``
    its validation robots), drawn in turn from one generator as the expanded library's."""
    n, seed = (c.unseen_robots, c.unseen_seed) if n is None else (n, seed)
    gen = torch.Generator().manual_seed(seed)
    return [sample_morphology(f"{prefix}{i:02d}", gen, c.ranges,
                              c.symmetries[i % len(c.symmetries)]) for i in range(n)]


def robot_lengths(study: TransferStudy) -> dict[str, list[float]]:
    """Each unseen robot's coxa, femur, tibia lengths per leg (metres), for the report."""
    return {c.robot.name: [round(v, 4) for v in c.robot.lengths().flatten().tolist()]
            for c in study.cells if c.kind == KINDS[0]}

