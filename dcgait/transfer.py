"""Which library gait transfers to a context: the library cross-evaluated, and a kernel
regression of each gait's reward on the context (the *transfer* ranker).

The factor graph and retrieval rank the library's gaits by how alike the contexts they were
learned for are to the query. The transfer ranker ranks them by how well each gait itself did
in the contexts nearest the query. Every library gait is rolled out in every library context on
seeds of their own (:class:`CrossEvaluation`, built by
:meth:`dcgait.studies.paper.PaperStudy.cross_evaluation`); a gait's predicted reward in a context
``q`` is the mean of its measured medians ``R[g, c]`` weighted by a softmax over the contexts'
distances to ``q`` (a Nadaraya-Watson regression):

    d(c, q) = |h_c - h_q| / height_scale + sum over legs and links |L_c - L_q| / length_scale
    R_hat(g, q) = sum_c softmax_c(-d(c, q)) R[g, c]

As a graphical model this is one discrete variable, the gait mode (which library gait), with a
factor of the context; its beams are whole gaits, never a mix of two.

Example:
    >>> from dcgait.robot import PRESETS
    >>> cross = CrossEvaluation((PRESETS["normal"], PRESETS["normal"]), torch.tensor([0.0, 0.02]),
    ...                         torch.tensor([[0.9, 0.1], [0.2, 0.6]], dtype=torch.float64))
    >>> cross.rank(PRESETS["normal"], 0.018, height_scale=0.002, length_scale=0.05)
    [1, 0]
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import Tensor

from .robot import LINKS, Morphology

__all__ = ["CrossEvaluation", "context_vector"]


def context_vector(robot: Morphology, height: float) -> Tensor:
    """A context as the regression sees it: the 18 link lengths (coxa, femur, tibia, each
    leg LF..RB) and the obstacle height, metres, ``19`` float64. Failed joints are not in it."""
    lengths = [length for link in LINKS for length in getattr(robot, link)]
    return torch.tensor([*lengths, height], dtype=torch.float64)


@dataclass(frozen=True)
class CrossEvaluation:
    """Every library gait's median reward in every library context.

    Args:
        robots: the ``C`` contexts' robots.
        heights: ``C`` obstacle heights, metres.
        rewards: ``G x C`` median rewards: gait ``g`` (library order) in context ``c``.
    """

    robots: tuple[Morphology, ...]
    heights: Tensor
    rewards: Tensor

    def __post_init__(self) -> None:
        c = len(self.robots)
        if self.heights.shape != (c,) or self.rewards.dim() != 2 or self.rewards.shape[1] != c:
            raise ValueError(f"cross evaluation: {c} robots, heights {tuple(self.heights.shape)}"
                             f" and rewards {tuple(self.rewards.shape)} (want C and G x C)")

    @property
    def contexts(self) -> list[tuple[str, float]]:
        """``(robot name, height)`` of each context, in column order."""
        return [(r.name, float(h)) for r, h in zip(self.robots, self.heights.tolist())]

    def scores(self, robot: Morphology, height: float, height_scale: float,
               length_scale: float, contexts: Tensor | None = None) -> Tensor:
        """Each gait's predicted reward for ``(robot, height)``, ``G`` float64.

        Args:
            height_scale, length_scale: the distance's scales, metres (> 0).
            contexts: ``C`` bool, the contexts the regression may use (default: all); a
                held-out context is left out here.

        Raises:
            ValueError: a scale not a positive finite number, or no context to use.
        """
        for name, scale in (("height_scale", height_scale), ("length_scale", length_scale)):
            if not (isinstance(scale, (int, float)) and math.isfinite(scale) and scale > 0):
                raise ValueError(f"transfer {name}={scale!r}: give a positive length in metres")
        use = torch.ones(len(self.robots), dtype=torch.bool) if contexts is None else contexts
        if not bool(use.any()):
            raise ValueError("transfer: no library context left to regress on")
        query = context_vector(robot, height)
        table = torch.stack([context_vector(r, float(h))
                             for r, h in zip(self.robots, self.heights.tolist())])
        distance = ((table[:, -1] - query[-1]).abs() / height_scale
                    + (table[:, :-1] - query[:-1]).abs().sum(1) / length_scale)
        weights = torch.softmax(-distance.masked_fill(~use, math.inf), 0)
        return self.rewards.to(torch.float64) @ weights

    def rank(self, robot: Morphology, height: float, height_scale: float, length_scale: float,
             contexts: Tensor | None = None, gaits: list[int] | None = None) -> list[int]:
        """Gait indices (of ``gaits``, default all) by predicted reward, best first; ties in
        index order."""
        scores = self.scores(robot, height, height_scale, length_scale, contexts)
        pool = list(range(self.rewards.shape[0])) if gaits is None else gaits
        return sorted(pool, key=lambda g: -float(scores[g]))
