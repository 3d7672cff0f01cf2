"""Benchmark factor-graph training: wall time and peak memory against library size.

    python scripts/bench_train.py                       # 27, 270 and 2700 examples, 1 thread
    python scripts/bench_train.py --scales 1 10 --threads 2
    python scripts/bench_train.py --optimum              # the shipped library: gap to the optimum,
                                                         # Newton and L-BFGS to it

Each size trains to convergence (conf/train/default.yaml settings) with the paper's features
(2,280,960 weights) on a synthetic library of distinct robots (``tests/conftest.py``), so 27
examples give 27 contexts and 27,216 labelled rows. Every size runs in a fresh process, whose
peak resident memory (``ru_maxrss``) is reported next to that of the same process before it
built anything.
"""

from __future__ import annotations

import argparse
import multiprocessing
import resource
import sys
import time
from pathlib import Path

import torch
import yaml

REPO = Path(__file__).resolve().parent.parent
CONF = REPO / "dcgait" / "conf"
BASE_EXAMPLES = 27


def run_size(examples: int, threads: int, queue) -> None:
    """Build and train one size; put its measurements on ``queue``."""
    torch.set_num_threads(threads)
    sys.path.insert(0, str(REPO / "tests"))  # the synthetic libraries the tests use
    from conftest import random_robots, synthetic_library

    from dcgait.factor_graph import FactorGraph
    from dcgait.features import Discretization, FeatureSpec
    from dcgait.training import LabelledSet, train

    spec = FeatureSpec.from_dict(yaml.safe_load((CONF / "features/paper.yaml").read_text()))
    cfg = yaml.safe_load((CONF / "train/default.yaml").read_text())
    base_rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    library = synthetic_library(examples, seed=0, robots=tuple(random_robots(examples, seed=7)))
    start = time.perf_counter()
    data = LabelledSet.from_library(library, spec, Discretization(spec.levels))
    build = time.perf_counter() - start
    _, metrics = train(FactorGraph(spec), data, cfg, seed=0)
    queue.put({"examples": examples, "rows": len(data), "contexts": len(data.contexts),
               "build_s": build, "base_rss_mb": base_rss / 1024,
               "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
               **metrics})


def optimum(threads: int) -> None:
    """Train on the shipped library with the configured optimizer, then to the gradient test
    with Newton's method and with L-BFGS; print the objectives, times, the configured
    optimizer's relative gap and the top-1 levels that differ from the optimum's."""
    torch.set_num_threads(threads)
    from dcgait.factor_graph import FactorGraph
    from dcgait.features import Discretization, FeatureSpec
    from dcgait.library import BehaviorLibrary
    from dcgait.training import LabelledSet, train

    spec = FeatureSpec.from_dict(yaml.safe_load((CONF / "features/paper.yaml").read_text()))
    cfg = yaml.safe_load((CONF / "train/default.yaml").read_text())
    data = LabelledSet.from_library(BehaviorLibrary.load(REPO / "dcgait/data/library.json"),
                                    spec, Discretization(spec.levels))
    configured, c = train(FactorGraph(spec), data, cfg)
    exact = cfg | {"dtype": "float64", "lr": 1.0}
    best, b = train(FactorGraph(spec), data, exact | {"optimizer": "newton", "epochs": 100})
    _, q = train(FactorGraph(spec), data, exact | {"optimizer": "lbfgs", "epochs": 5000,
                                                   "log_every": 50})
    with torch.no_grad():
        x = data.contexts.double()
        differ = (configured.double().log_p_true(x).argmax(-1)
                  != best.log_p_true(x).argmax(-1))
    print(f"threads={threads}, shipped library, {len(data):,} rows, {len(data.contexts)} "
          "contexts")
    print(f"{cfg['optimizer']}: objective {c['loss']:.8f} in {c['seconds']:.2f} s "
          f"({c['epochs']} epochs)")
    for name, m in (("newton", b), ("lbfgs", q)):
        print(f"{name}: objective {m['loss']:.8f} in {m['seconds']:.2f} s ({m['epochs']} "
              f"iterations, gradient norm {m['gradient_norm']:.1e}, gap bound "
              f"{m['gap_bound']:.1e}, relative gap bound {m['gap_bound'] / m['loss']:.1e})")
    print(f"newton is {q['seconds'] / b['seconds']:.1f}x faster than lbfgs; lbfgs - newton "
          f"objective {q['loss'] - b['loss']:+.1e}")
    print(f"relative gap of {cfg['optimizer']}: {(c['loss'] - b['loss']) / b['loss']:.2e}; "
          f"top-1 levels that differ: {int(differ.sum())} of {differ.numel()}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scales", type=int, nargs="+", default=[1, 10, 100],
                        help="library sizes as multiples of 27 examples")
    parser.add_argument("--threads", type=int, default=1, help="torch intra-op threads")
    parser.add_argument("--optimum", action="store_true",
                        help="the shipped library's gap to its objective's optimum instead")
    args = parser.parse_args()
    if args.optimum:
        optimum(args.threads)
        return
    context = multiprocessing.get_context("spawn")
    results = []
    print(f"threads={args.threads}, paper features, conf/train/default.yaml")
    print(f"{'examples':>8} {'rows':>10} {'build s':>8} {'train s':>8} {'epochs':>6} "
          f"{'s/epoch':>8} {'loss':>8} {'acc':>6} {'peak MB':>8} {'base MB':>8}")
    for scale in args.scales:
        queue = context.Queue()
        worker = context.Process(target=run_size,
                                 args=(BASE_EXAMPLES * scale, args.threads, queue))
        worker.start()
        r = queue.get()
        worker.join()
        results.append(r)
        print(f"{r['examples']:>8} {r['rows']:>10,} {r['build_s']:>8.2f} {r['seconds']:>8.2f} "
              f"{r['epochs']:>6} {r['seconds'] / r['epochs']:>8.4f} {r['loss']:>8.5f} "
              f"{r['nearest_level_accuracy']:>6.4f} {r['peak_rss_mb']:>8.0f} "
              f"{r['base_rss_mb']:>8.0f}" + ("" if r["converged"] else "  (not converged)"),
              flush=True)
    first = results[0]
    for r in results[1:]:
        per_epoch = (r["seconds"] / r["epochs"]) / (first["seconds"] / first["epochs"])
        memory = (r["peak_rss_mb"] - r["base_rss_mb"]) / (first["peak_rss_mb"]
                                                           - first["base_rss_mb"])
        print(f"x{r['examples'] // first['examples']} examples: train time "
              f"x{r['seconds'] / first['seconds']:.1f}, time per epoch x{per_epoch:.1f}, "
              f"peak memory above base x{memory:.1f}")


if __name__ == "__main__":
    main()
