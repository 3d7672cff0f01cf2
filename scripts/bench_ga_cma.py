"""GA against CMA-ES at equal numbers of rollouts, on library entries' worlds.

    python scripts/bench_ga_cma.py [--evaluations 200] [--entries normal_h0.000_s0 ...]

Both optimise the same fitness (median reward over the GA's rollout seeds) from the same
budget of candidate evaluations; prints the best reward reached after 25 %, 50 % and 100 %
of the budget, and the rollouts spent.
"""

from __future__ import annotations

import argparse

from dcgait.evaluators import ProcessPoolEvaluator
from dcgait.ga import RolloutFitness
from dcgait.library import BehaviorLibrary
from dcgait.plans import ga_rollout_seeds
from dcgait.sim import SimConfig, Terrain
from dcgait.studies.efficiency import cma_trace, ga_trace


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
            traces = {"GA": ga_trace(fitness, args.evaluations, args.seed, population=20),
                      "CMA-ES": cma_trace(fitness, args.evaluations, args.seed, popsize=10)}
            for name, trace in traces.items():
                marks = [trace[max(0, int(f * len(trace)) - 1)] for f in (0.25, 0.5, 1.0)]
                print(f"{key:<20} {name:<7} " + " ".join(f"{m:7.3f}" for m in marks)
                      + f"  {2 * len(trace)}")


if __name__ == "__main__":
    main()
