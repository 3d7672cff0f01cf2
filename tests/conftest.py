"""Shared test helpers: synthetic behavior libraries whose gaits follow a known rule, damaged
robots, the repository's configs, running its scripts, and a cheap GA fitness."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import torch
import yaml

from dcgait.cpg import TRIPOD_K, param_bounds
from dcgait.factor_graph import FactorGraph
from dcgait.features import Discretization, FeatureSpec
from dcgait.ga import GAConfig
from dcgait.library import BehaviorLibrary, Example
from dcgait.robot import PRESETS, JointFault, Morphology
from dcgait.training import LabelledSet, train

REPO = Path(__file__).resolve().parent.parent
#: The same directory, by the name the features and export tests use.
ROOT = REPO

# -- scripts ------------------------------------------------------------------------------

FAST = ["evaluator=serial", "sim.duration=0.5", "sim.startup=0.1", "sim.settle=0.05"]


def run(script: str, *args: str, cwd: Path = REPO) -> subprocess.CompletedProcess:
    job = Path(script).stem
    command = ["-m", f"dcgait.jobs.{job}"] if (REPO / "dcgait" / "jobs" / script).is_file() \
        else [f"scripts/{script}"]
    return subprocess.run([sys.executable, *command, *args], cwd=cwd,
                          capture_output=True, text=True, timeout=600)


#: The robot's interpreter: -I ignores PYTHON* variables, the user site and the working
#: directory; -S skips site, so no .pth file installs dcgait's editable-install finder. Only
#: the directory holding torch (and its dependencies) is added back, by hand.
ISOLATED = [sys.executable, "-I", "-S", "-c"]
TORCH_SITE = str(Path(torch.__file__).resolve().parents[1])

# -- a cheap GA fitness -------------------------------------------------------------------

LO, HI = param_bounds()
TARGET = LO + 0.3 * (HI - LO)


def quadratic(params: torch.Tensor) -> torch.Tensor:
    """A cheap synthetic fitness with its optimum at TARGET."""
    return -(((params - TARGET) / (HI - LO)) ** 2).sum(dim=1)


CONFIG = GAConfig(population=20, generations=8, offspring=5, rollouts=1)

# -- library plans and damage -------------------------------------------------------------

EXPANDED = yaml.safe_load((REPO / "dcgait/conf/library/expanded.yaml").read_text())["library"]
SAMPLED = EXPANDED["sampled"]
NORMAL = PRESETS["normal"]
SMALL = yaml.safe_load((ROOT / "dcgait/conf/features/small.yaml").read_text())
DAMAGE = {"torque": [0.0, 0.03], "locked_angle": [0.0, 0.5]}
SMALL_DAMAGE = {**SMALL, "context": {**SMALL["context"], "damage": DAMAGE}}

# -- synthetic libraries ------------------------------------------------------------------

#: Links are drawn between the paper's "normal" and "tall" lengths (Sec. IV), metres.
LINK_RANGES = ((0.05, 0.1), (0.0191, 0.03), (0.1206, 0.24))
#: Obstacle heights are drawn from 0, 0.005, ..., 0.05 m.
HEIGHTS = tuple(round(0.005 * i, 3) for i in range(11))
#: Obstacle heights at which a's level steps up (paper thresholds).
HEIGHT_STEPS = (0.02, 0.04)
#: Tibia lengths at which b's level steps up (between the paper's depth thresholds).
TIBIA_STEPS = (0.15, 0.18, 0.21)


def synthetic_levels(lengths: torch.Tensor, obstacle_height: float) -> torch.Tensor:
    """The rule behind :func:`synthetic_library`, as levels of a 21-level discretization.

    - ``a_i``: level ``6 + 4 * #{t in HEIGHT_STEPS : obstacle_height >= t}`` (6, 10, 14),
      higher steps for higher obstacles;
    - ``b_i``: level ``4 + 3 * #{t in TIBIA_STEPS : tibia_i >= t}`` (4, 7, 10, 13), leg i's own
      tibia;
    - ``K``: the tripod gait (levels 7, 10, 13 for -1, 0, +1).

    Args:
        lengths: ``6 x 3`` leg lengths.
        obstacle_height: metres.

    Returns:
        ``48`` long levels.
    """
    a = 6 + 4 * sum(obstacle_height >= t for t in HEIGHT_STEPS)
    tibia = lengths[:, 2]
    b = 4 + 3 * sum((tibia >= t).long() for t in TIBIA_STEPS)
    k = torch.tensor(TRIPOD_K).mul(3).add(10).round().long()
    return torch.cat([torch.full((6, 1), a), b.unsqueeze(1), k], dim=1).flatten()


def random_robots(n: int, seed: int = 1234) -> list[Morphology]:
    """``n`` morphologies with each leg's links uniform in :data:`LINK_RANGES`."""
    g = torch.Generator().manual_seed(seed)
    lo, hi = torch.tensor(LINK_RANGES, dtype=torch.float64).T
    return [Morphology.from_lengths(f"random{i}", lo + (hi - lo) * torch.rand(
        6, 3, generator=g, dtype=torch.float64)) for i in range(n)]


#: The paper's five presets and five random robots.
ROBOTS: tuple[Morphology, ...] = (*PRESETS.values(), *random_robots(5))


def synthetic_library(n: int, seed: int = 0, robots: tuple[Morphology, ...] | None = None,
                      ) -> BehaviorLibrary:
    """``n`` examples of random (robot, obstacle height) with gaits by :func:`synthetic_levels`.

    Args:
        n: examples.
        seed: of the draws.
        robots: to draw from; ``None`` for :data:`ROBOTS`. Heights come from :data:`HEIGHTS`.

    Each parameter value lies at the rule's level plus a uniform jitter of at most 0.4 level
    steps, so it discretizes back to that level.
    """
    g = torch.Generator().manual_seed(seed)
    robots = ROBOTS if robots is None else robots
    low, high = param_bounds()
    examples = []
    for i in range(n):
        robot = robots[int(torch.randint(len(robots), (1,), generator=g))]
        lengths = robot.lengths()
        height = HEIGHTS[int(torch.randint(len(HEIGHTS), (1,), generator=g))]
        levels = synthetic_levels(lengths, height)
        jitter = 0.8 * torch.rand(48, generator=g, dtype=torch.float64) - 0.4
        params = torch.clamp(low + (levels + jitter) * (high - low) / 20, low, high)
        examples.append(Example(f"{robot.name}_h{height:.3f}_{i}", "walk",
                                {"obstacle_height": height}, robot, tuple(params.tolist()),
                                reward=0.0, seed=seed))
    return BehaviorLibrary(examples, {"generator": "tests/conftest.py synthetic_library",
                                      "n": n, "seed": seed})


# -- damaged robots -----------------------------------------------------------------------


def _damaged_library(n: int = 60, seed: int = 0) -> BehaviorLibrary:
    """Synthetic examples whose rule has a damage term: a leg with a locked femur gets its
    amplitude ``a`` at level 18 (it cannot lift, so the rule says: swing wide)."""
    g = torch.Generator().manual_seed(seed)
    low, high = param_bounds()
    intact = synthetic_library(n // 2, seed=seed, robots=(NORMAL, PRESETS["tall"]))
    library = BehaviorLibrary([Example(f"intact_{ex.id}", ex.behavior, ex.terrain,
                                       ex.morphology, ex.params, ex.reward) for ex in intact])
    for i in range(n - n // 2):
        leg = int(torch.randint(6, (1,), generator=g))
        base = (NORMAL, PRESETS["tall"])[i % 2]
        robot = base.with_faults([JointFault(leg, "femur", locked=0.6)], f"d{i}")
        height = 0.01 * int(torch.randint(6, (1,), generator=g))
        levels = synthetic_levels(robot.lengths(), height)
        levels[8 * leg] = 18
        params = torch.clamp(low + levels * (high - low) / 20, low, high)
        library.add(Example(f"d{i}_h{height:.3f}", "walk", {"obstacle_height": height}, robot,
                            tuple(params.tolist()), 0.0))
    return library


@pytest.fixture(scope="module")
def damage_model():
    spec = FeatureSpec(SMALL_DAMAGE)
    data = LabelledSet.from_library(_damaged_library(), spec, Discretization(spec.levels))
    return train(FactorGraph(spec), data, {"epochs": 300, "lr": 0.05}, seed=0)[0]


# -- the adaptation studies' inputs -------------------------------------------------------


@pytest.fixture(scope="module")
def library_and_map():
    """The shipped library and a map of its first 6 gaits (seeded random duty factors,
    rewards 0.1 .. 0.6) as the normal robot's: ``(library, {"normal": map})``."""
    from dcgait.adapt import GaitMap
    from dcgait.library import DEFAULT_LIBRARY

    library = BehaviorLibrary.load(DEFAULT_LIBRARY)
    params = torch.stack([ex.params_tensor() for ex in library][:6]).to(torch.float64)
    g = torch.Generator().manual_seed(0)
    gait_map = GaitMap(params, torch.rand(6, 6, generator=g, dtype=torch.float64),
                       torch.linspace(0.1, 0.6, 6, dtype=torch.float64))
    return library, {"normal": gait_map}
