"""Latency of one adaptation step: tell a trial, then ask for the next gait.

A step builds the GP on the trials so far (fixed hyperparameters: one Cholesky factor),
draws the perturbations of the recommended gait and maximizes the acquisition with
``optimize_acqf_discrete`` over every untried candidate: a synthetic IT&E map of
``--candidates`` gaits plus ``--refine`` perturbations. Each of ``--runs`` loops (its own map
seed) runs ``--trials`` trials on a noisy toy reward; the first loop warms up and is not
counted. Prints the median step time by number of trials so far, one torch thread::

    python scripts/bench_adapt.py                      # 10,000 candidates, UCB
    python scripts/bench_adapt.py --acquisition qlognei --runs 2
"""

from __future__ import annotations

import argparse
import statistics
import time

import torch

from dcgait.adapt import Adaptation, ITEPrior
from dcgait.cpg import param_bounds


def synthetic_map(n: int, seed: int) -> ITEPrior:
    """``n`` random gaits with random duty factors; reward peaks at duty factors 0.5."""
    g = torch.Generator().manual_seed(seed)
    lo, hi = param_bounds()
    params = lo + (hi - lo) * torch.rand(n, 48, generator=g, dtype=torch.float64)
    duty = torch.rand(n, 6, generator=g, dtype=torch.float64)
    reward = 0.8 - 2 * (duty - 0.5).square().sum(1) + 0.1 * torch.randn(
        n, generator=g, dtype=torch.float64)
    return ITEPrior(params, duty, reward)


def steps(args, seed: int) -> dict[int, tuple[float, float]]:
    """Wall and CPU seconds of each tell + ask, by the number of trials told in it."""
    loop = Adaptation(synthetic_map(args.candidates, seed), acquisition=args.acquisition,
                      refine=args.refine, stop_ratio=None, max_trials=args.trials + 1,
                      seed=seed)
    noise = torch.Generator().manual_seed(seed + 1)
    gait, out = loop.ask(), {}
    for n in range(1, args.trials + 1):
        reward = gait.prior_mean - 0.3 + 0.3 * float(torch.randn((), generator=noise))
        wall, cpu = time.perf_counter(), time.process_time()
        loop.tell(gait, reward)
        gait = loop.ask()
        out[n] = time.perf_counter() - wall, time.process_time() - cpu
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--candidates", type=int, default=10_000)
    parser.add_argument("--refine", type=int, default=256)
    parser.add_argument("--trials", type=int, default=32)
    parser.add_argument("--runs", type=int, default=6)
    parser.add_argument("--acquisition", default="ucb")
    args = parser.parse_args()
    torch.set_num_threads(1)
    runs = [steps(args, seed) for seed in range(args.runs)][1:]
    print(f"one adaptation step (tell + ask), {args.candidates:,} map gaits + {args.refine} "
          f"perturbations, {args.acquisition}, one thread, median of {len(runs)} loops:")
    # CPU time beside wall time: on a shared machine the wall clock also counts the time
    # other processes held the core
    for lo, hi in [(1, 1), (2, 8), (9, 16), (17, 32)]:
        if lo > args.trials:
            break
        told = range(lo, min(hi, args.trials) + 1)
        wall = [1e3 * run[n][0] for run in runs for n in told]
        cpu = [1e3 * run[n][1] for run in runs for n in told]
        print(f"  after {lo:2d}-{told[-1]:2d} trials: wall median {statistics.median(wall):6.1f} "
              f"ms (max {max(wall):6.1f}), CPU median {statistics.median(cpu):6.1f} ms")
    wall = statistics.median(1e3 * t[0] for run in runs for t in run.values())
    cpu = statistics.median(1e3 * t[1] for run in runs for t in run.values())
    print(f"every step: wall median {wall:.1f} ms, CPU median {cpu:.1f} ms "
          f"({'within' if wall <= 50 else 'ABOVE'} the 50 ms goal by the wall clock)")


if __name__ == "__main__":
    main()
