"""The methods both studies compare, written once.

Each is a proposer (:class:`dcgait.proposers.Proposer`): ``(study, cell, generator)`` in,
``n x 48`` candidates out. A study registers them under its own labels and offers them:

* ``config.width`` (the beam width: every method offers as many gaits) and
  ``config.screen`` (the screening budget, ``{proposals, screen_rollouts, keep}``), with
  ``config.group`` naming its settings in errors;
* ``pool``: the library examples retrieval and the context-free model answer from, and
  ``baseline_model``: the factor graph whose features and grid they use;
* ``context_free``: the context-free model's beams (``width x 48``), searched once;
* ``ga_gait(robot, height)``: the GA gait of a cell, ``random_low`` and ``random_high``: the
  range random gaits are drawn in.
"""

from __future__ import annotations

import torch

from ..baselines import marginal_table, retrieve
from ..ga import random_params
from ..proposers import Cell
from ..search import beam_search

__all__ = ["context_free", "context_free_beams", "ga", "ga_snapped", "random", "random_screened",
           "retrieval", "screen_budget"]


def ga(study, cell: Cell, generator: torch.Generator) -> torch.Tensor:
    """The GA gait of the cell, ``1 x 48``."""
    return study.ga_gait(cell.robot, cell.height).params_tensor()[None]


def ga_snapped(study, cell: Cell, generator: torch.Generator) -> torch.Tensor:
    """The GA gait moved to the baseline model's grid, ``1 x 48``: what any model on that
    grid can reach of it."""
    gait = study.ga_gait(cell.robot, cell.height).params_tensor()
    return study.baseline_model.discretization.snap(gait)[None].double()


def random(study, cell: Cell, generator: torch.Generator) -> torch.Tensor:
    """``config.width`` uniform gaits with symmetric coupling in the range the study's
    libraries span (``random_low``, ``random_high``)."""
    return random_params(study.config.width, generator, symmetric=True,
                         low=study.random_low, high=study.random_high)


def random_screened(study, cell: Cell, generator: torch.Generator) -> torch.Tensor:
    """As many uniform gaits as the screening budget's proposals."""
    return random_params(screen_budget(study)["proposals"], generator, symmetric=True,
                         low=study.random_low, high=study.random_high)


def retrieval(study, cell: Cell, generator: torch.Generator) -> torch.Tensor:
    """The pool's gaits of the ``config.width`` contexts nearest to the cell."""
    return retrieve(study.pool, study.baseline_model.spec, cell.robot, cell.height,
                    study.config.width)


def context_free(study, cell: Cell, generator: torch.Generator) -> torch.Tensor:
    """The context-free model's beams, the same in every cell."""
    return study.context_free


def context_free_beams(pool, discretization, width: int) -> torch.Tensor:
    """The ``width`` most likely gaits under each parameter's marginal level frequencies in
    ``pool`` (no context), ``width x 48``."""
    levels, _ = beam_search(marginal_table(pool, discretization), width)
    return discretization.to_values(levels).double()


def screen_budget(study) -> dict:
    """The study's screening budget; a one-line error when it has none."""
    if not study.config.screen:
        raise ValueError(f"the screened methods need a screening budget "
                         f"({study.config.group}.screen: proposals, screen_rollouts, keep)")
    return study.config.screen
