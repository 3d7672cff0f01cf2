"""Shared test helpers: synthetic behavior libraries whose gaits follow a known rule."""

from __future__ import annotations

import torch

from dcgait.cpg import TRIPOD_K, param_bounds
from dcgait.library import BehaviorLibrary, Example
from dcgait.robot import PRESETS, Morphology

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
