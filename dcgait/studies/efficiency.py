"""Sample efficiency: the best reward reached against rollouts spent, method by method.

Every candidate a method proposes is rolled out and recorded (:class:`Recorded`); the trace
is the running best (:func:`running_best`) of the GA from scratch (:func:`ga_trace`), CMA-ES
(:func:`cma_trace`) and the sampling methods, and :func:`rollouts_to_reach` reads off when it
first reaches a target. The best of many candidates on few rollouts is mostly their luck,
so the studies re-roll each method's incumbent on fresh seeds at :data:`EFFICIENCY_POINTS`.
"""

from __future__ import annotations

import numpy as np
import torch

from ..cpg import NUM_PARAMS, param_bounds
from ..ga import GAConfig, RolloutFitness, SteadyStateGA


class Recorded:
    """A fitness that keeps every candidate it scores, in order (for incumbents)."""

    def __init__(self, fitness: RolloutFitness) -> None:
        self.fitness, self.seeds = fitness, fitness.seeds
        self._params: list[torch.Tensor] = []
        self._scores: list[torch.Tensor] = []

    def __call__(self, params: torch.Tensor) -> torch.Tensor:
        scores = self.fitness(params)
        self._params.append(params.detach().clone())
        self._scores.append(torch.as_tensor(scores, dtype=torch.float64))
        return scores

    def candidates(self, budget: int) -> tuple[torch.Tensor, torch.Tensor]:
        """The first ``budget`` candidates (``n x 48``) and their scores (``n``)."""
        return torch.cat(self._params)[:budget], torch.cat(self._scores)[:budget]


#: candidates after which the efficiency study re-rolls each method's incumbent on fresh seeds
EFFICIENCY_POINTS = (4, 8, 16, 32)


EFFICIENCY_METHODS = ("graphical_model", "context_free", "random", "cma_es", "ga_scratch",
                      "retrieval")


def running_best(scores: torch.Tensor) -> list[float]:
    """The best score so far after each candidate."""
    return torch.cummax(torch.as_tensor(scores, dtype=torch.float64), 0).values.tolist()


def ga_trace(fitness: RolloutFitness, budget: int, seed: int, population: int) -> list[float]:
    """Best fitness so far after each of ``budget`` candidates of the GA from scratch."""
    ga = GAConfig(population=population, generations=max(0, budget // population - 1),
                  offspring=population // 2, tournament=min(3, population),
                  rollouts=len(fitness.seeds), include_tripod=False)
    recorded = Recorded(fitness)
    SteadyStateGA(recorded, ga, seed=seed).run(progress=False)
    return running_best(recorded.candidates(budget)[1])


def cma_trace(fitness, budget: int, seed: int, popsize: int = 8) -> list[float]:
    """Best fitness so far after each of ``budget`` candidates of CMA-ES (``cma``) from the
    middle of the ranges, in coordinates normalized to [0, 1]."""
    import cma

    lo, hi = (b.numpy() for b in param_bounds())
    es = cma.CMAEvolutionStrategy(np.full(NUM_PARAMS, 0.5), 0.3, {
        "bounds": [0, 1], "popsize": popsize, "seed": seed % (2**31 - 1) + 1, "verbose": -9})
    recorded, evaluated = Recorded(fitness), 0
    while evaluated < budget:
        x = np.array(es.ask())
        scores = recorded(torch.from_numpy(lo + x * (hi - lo)))
        evaluated += len(scores)
        es.tell(list(x), (-scores.numpy()).tolist())
    return running_best(recorded.candidates(budget)[1])


def rollouts_to_reach(trace: list[float], target: float, rollouts_per_candidate: int) -> int | None:
    """Rollouts spent before the running best first reaches ``target`` (None: never)."""
    for i, best in enumerate(trace):
        if best >= target:
            return (i + 1) * rollouts_per_candidate
    return None
