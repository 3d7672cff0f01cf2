"""Latency of the exact beam search against a naive left-to-right beam search.

Prints the median latency of one ``P x L`` query (eager and TorchScript), the batched
throughput, and the naive sequential search (one step per parameter) for comparison::

    python scripts/bench_beam.py            # the paper's 48 x 21, width 8, one thread
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
import warnings
from collections.abc import Callable

import torch
from torch import Tensor

from dcgait.search import BeamSearch, beam_search


def sequential_beam_search(log_p_true: Tensor, width: int) -> tuple[Tensor, Tensor]:
    """Naive beam search, one parameter per step, in the log domain (h2sl's loop, fixed).

    Args:
        log_p_true: ``P x L`` table.
        width: The beam width.

    Returns:
        ``levels`` (``width x P``) and ``log_likelihood`` (``width``); ties in arbitrary order.
    """
    num_params, num_levels = log_p_true.shape
    scores = torch.zeros(1, dtype=log_p_true.dtype)
    levels = torch.zeros((1, 0), dtype=torch.long)
    for p in range(num_params):
        grid = (scores.unsqueeze(1) + log_p_true[p].unsqueeze(0)).flatten()
        top = torch.topk(grid, min(width, grid.numel()))
        row = torch.div(top.indices, num_levels, rounding_mode="floor")
        level = torch.remainder(top.indices, num_levels)
        levels = torch.cat((levels[row], level.unsqueeze(1)), dim=1)
        scores = top.values
    return levels, scores


def median_seconds(call: Callable[[], object], repeats: int, warmup: int) -> float:
    """Median wall time of one call, after ``warmup`` calls."""
    for _ in range(warmup):
        call()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        call()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--params", type=int, default=48, help="P, parameters")
    parser.add_argument("--levels", type=int, default=21, help="L, levels per parameter")
    parser.add_argument("--width", type=int, default=8, help="beam width")
    parser.add_argument("--batch", type=int, default=256, help="B for the throughput figure")
    parser.add_argument("--repeats", type=int, default=2000, help="timed single queries")
    parser.add_argument("--batch-repeats", type=int, default=30, help="timed batched queries")
    parser.add_argument("--threads", type=int, default=1, help="torch intra-op threads")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    torch.set_num_threads(args.threads)
    generator = torch.Generator().manual_seed(args.seed)
    shape = (args.params, args.levels)
    table = torch.randn(shape, generator=generator).log_softmax(-1)
    batch = torch.randn((args.batch, *shape), generator=generator).log_softmax(-1)
    width, warmup = args.width, 200

    module = BeamSearch(width)
    with warnings.catch_warnings():
        # TorchScript is deprecated since torch 2.9 but is the robot's artifact format.
        warnings.simplefilter("ignore", DeprecationWarning)
        scripted = torch.jit.script(module)
        scripted_sequential = torch.jit.script(sequential_beam_search)

    # The naive search must find the same scores, or the comparison means nothing.
    _, expected = beam_search(table, width)
    _, naive = sequential_beam_search(table, width)
    torch.testing.assert_close(naive, expected)

    single = table.unsqueeze(0)
    single_queries = {
        "beam_search() eager, with input checks": lambda: beam_search(table, width),
        "BeamSearch eager": lambda: module(single),
        "BeamSearch TorchScript": lambda: scripted(single),
        f"naive sequential eager ({args.params} steps)": lambda: sequential_beam_search(
            table, width
        ),
        f"naive sequential TorchScript ({args.params} steps)": lambda: scripted_sequential(
            table, width
        ),
    }
    seconds = {
        name: median_seconds(call, args.repeats, warmup) for name, call in single_queries.items()
    }
    naive_eager = seconds[f"naive sequential eager ({args.params} steps)"]

    load = ", ".join(f"{value:.1f}" for value in os.getloadavg())
    print(
        f"beam search {args.params} x {args.levels}, width {width}, {args.threads} thread(s), "
        f"torch {torch.__version__}, {os.cpu_count()} CPUs, load average {load}"
    )
    print(f"{'one query, median':52s} {'us':>9s} {'naive eager / this':>20s}")
    for name, value in seconds.items():
        print(f"  {name:50s} {value * 1e6:9.1f} {naive_eager / value:19.1f}x")

    print(f"batched B={args.batch}, median per batch")
    for name, call in {
        "BeamSearch eager": lambda: module(batch),
        "BeamSearch TorchScript": lambda: scripted(batch),
    }.items():
        value = median_seconds(call, args.batch_repeats, warmup=3)
        print(
            f"  {name:50s} {value * 1e3:9.2f} ms = {value / args.batch * 1e6:.1f} us/query, "
            f"{args.batch / value:,.0f} queries/s"
        )


if __name__ == "__main__":
    main()
