"""GA against CMA-ES at equal numbers of rollouts, on library entries' worlds.

    python scripts/bench_search.py [--evaluations 200] [--entries normal_h0.000_s0 ...]

Both optimise the same fitness (median reward over the GA's rollout seeds) from the same
budget of candidate evaluations; prints the best reward reached after 25 %, 50 % and 100 %
of the budget, and the rollouts spent.
"""

from __future__ import annotations

import argparse

import cma
import numpy as np
import torch

from dcgait.cpg import param_bounds
from dcgait.evaluators import ProcessPoolEvaluator
from dcgait.ga import GAConfig, RolloutFitness, SteadyStateGA
from dcgait.library import BehaviorLibrary, ga_rollout_seeds
from dcgait.sim import SimConfig, Terrain


class Counting:
    """Wrap a fitness and record the best value after every evaluation."""

    def __init__(self, fitness):
        self.fitness, self.trace = fitness, []

    def __call__(self, params: torch.Tensor) -> torch.Tensor:
        scores = self.fitness(params)
        for s in scores.tolist():
            self.trace.append(max(s, self.trace[-1]) if self.trace else s)
        return scores


def run_ga(fitness, evaluations: int, seed: int) -> list[float]:
    population = 20
    config = GAConfig(population=population, generations=max(0, evaluations // population - 1),
                      offspring=10, rollouts=len(fitness.seeds), include_tripod=False)
    counted = Counting(fitness)
    SteadyStateGA(counted, config, seed=seed).run(progress=False)
    return counted.trace[:evaluations]


def run_cma(fitness, evaluations: int, seed: int) -> list[float]:
    lo, hi = (b.numpy() for b in param_bounds())
    counted = Counting(fitness)
    es = cma.CMAEvolutionStrategy(np.full(48, 0.5), 0.3, {
        "bounds": [0, 1], "popsize": 10, "seed": seed + 1, "verbose": -9})
    while len(counted.trace) < evaluations:
        x = np.array(es.ask())
        scores = counted(torch.from_numpy(lo + x * (hi - lo)))
        es.tell(list(x), (-scores.numpy()).tolist())
    return counted.trace[:evaluations]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--evaluations", type=int, default=200)
    parser.add_argument("--entries", nargs="+",
                        default=["normal_h0.000_s0", "normal_h0.050_s0", "tall_h0.030_s0"])
    parser.add_argument("--seed", type=int, default=7)
    args = parser.parse_args()
    library = BehaviorLibrary.load()
    print(f"budget {args.evaluations} candidates x 2 rollouts, both methods; best reward so far")
    print(f"{'entry':<20} {'method':<7} {'25%':>7} {'50%':>7} {'100%':>7}  rollouts")
    with ProcessPoolEvaluator(SimConfig()) as ev:
        for key in args.entries:
            ex = library[key]
            fitness = RolloutFitness(ev, ex.morphology, Terrain(**ex.terrain),
                                     ga_rollout_seeds(args.seed, 2))
            for name, method in (("GA", run_ga), ("CMA-ES", run_cma)):
                trace = method(fitness, args.evaluations, args.seed)
                marks = [trace[max(0, int(f * len(trace)) - 1)] for f in (0.25, 0.5, 1.0)]
                print(f"{key:<20} {name:<7} " + " ".join(f"{m:7.3f}" for m in marks)
                      + f"  {2 * len(trace)}")


if __name__ == "__main__":
    main()
