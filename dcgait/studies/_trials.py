"""The adaptation study's trials: a run's log of them with its recommendation per
checkpoint, and the search baselines as ask/tell objects over the 48 parameters (uniform
random gaits; CMA-ES, ``cma``, from the pre-damage gait in the unit cube)."""

from __future__ import annotations

import numpy as np
import torch

from ..cpg import param_bounds
from ..ga import random_params


class TrialLog:
    """One run's trials and, per checkpoint (a trial count), the gait recommended once the
    trials that fit its budget were spent."""

    def __init__(self, checkpoints: list[int], budget: int, rollouts: int) -> None:
        self.checkpoints, self.budget, self.rollouts = checkpoints, budget, rollouts
        self.trials: list[dict] = []
        self.recommended: dict[str, dict] = {}
        self.stopped = False

    @property
    def used(self) -> int:
        return sum(t["rollouts"] for t in self.trials)

    def mark(self, params: torch.Tensor, label: str) -> None:
        """The current recommendation, for every checkpoint it is the last one before."""
        used = self.used
        for t in self.checkpoints:
            if str(t) not in self.recommended and used <= t and (
                    used + self.rollouts > t or used >= self.budget or self.stopped):
                self.recommended[str(t)] = {"params": params, "label": label, "used": used}


class RandomSearch:
    """Uniform gaits (:func:`dcgait.ga.random_params`), seeded; a reward changes nothing."""

    def __init__(self, n: int, seed: int) -> None:
        g = torch.Generator().manual_seed(seed)
        self._proposals = iter(random_params(n, g))

    def ask(self) -> torch.Tensor:
        return next(self._proposals)

    def tell(self, reward: float) -> None:
        pass


class CMASearch:
    """CMA-ES from ``start`` (``48``) with step ``sigma`` in the unit cube of
    :func:`dcgait.cpg.param_bounds`; a generation is told once all of it was tried."""

    def __init__(self, start: torch.Tensor, sigma: float, seed: int) -> None:
        import cma

        self.lo, self.hi = param_bounds(torch.float64)
        x0 = ((start - self.lo) / (self.hi - self.lo)).clamp(0, 1).numpy()
        self.es = cma.CMAEvolutionStrategy(x0, sigma, {"bounds": [0, 1],
                                                       "seed": seed % 2**31 + 1, "verbose": -9})
        self.pending: list = []
        self.told: list = []

    def ask(self) -> torch.Tensor:
        if not self.pending:
            self.pending.extend(self.es.ask())
            self.told.clear()
        x = self.pending.pop(0)
        self.told.append([x, None])
        return self.lo + torch.as_tensor(np.clip(x, 0, 1)) * (self.hi - self.lo)

    def tell(self, reward: float) -> None:
        self.told[-1][1] = -reward  # cma minimizes
        if not self.pending:
            self.es.tell([x for x, _ in self.told], [v for _, v in self.told])
