"""Benchmark the simulator and evaluators, as ratios measured in one run.

    python scripts/bench_sim.py [--rollouts 96] [--duration 3.0] [--repeats 3]

Prints: rollouts/s with 1 and 2 pool workers (goal: 2 workers >= 1.9x one), Ray against the
pool on the same batch, the controller's per-step overhead against bare stepSimulation of
the same world (goal: <= 10 %), and two independent serial processes on half the batch each
against one on all of it: the speed-up the machine's two cores give this work with no pool
at all. Every worker's world is loaded before the timing (a
worker that loads it inside the timed batch costs the 2-worker figure about 0.3x). The CPG
of a batch is integrated in the calling process (its cost hardly depends on the batch size);
the pool integrates a large batch in two halves, the second while its workers run the
first, so only the first half's integration is serial (Amdahl); the whole batch's
integration time is printed too.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from dcgait.cpg import tripod_params
from dcgait.evaluators import ProcessPoolEvaluator, RayEvaluator, SerialEvaluator
from dcgait.robot import PRESETS
from dcgait.sim import SimConfig, Terrain, World, cpg_targets, perturbation


def rate(evaluator, robot, terrain, params, seeds) -> float:
    # Start the workers and load every worker's world: a chunk per worker, twice, since a
    # worker that has not loaded the world yet would load it inside the timed batch.
    warm = 2 * getattr(evaluator, "workers", 1) * evaluator.chunk_size
    evaluator.evaluate(robot, terrain, params[:warm], seeds[:warm])
    start = time.perf_counter()
    evaluator.evaluate(robot, terrain, params, seeds)
    return len(seeds) / (time.perf_counter() - start)


def _independent_half(config, robot, terrain, params, seeds, barrier, results) -> None:
    torch.set_num_threads(1)
    ev = SerialEvaluator(config)
    ev.evaluate(robot, terrain, params[:1], seeds[:1])  # load the world first
    barrier.wait()
    start = time.perf_counter()
    ev.evaluate(robot, terrain, params, seeds)
    results.put(time.perf_counter() - start)


def independent_rate(config, robot, terrain, params, seeds, processes: int = 2) -> float:
    """Rollouts/s of ``processes`` independent serial processes, each on its share of the
    batch and started together: what the machine's cores give the same work with no pool
    (no task queue, no result transfer)."""
    import multiprocessing as mp

    ctx = mp.get_context("spawn")
    barrier, results = ctx.Barrier(processes), ctx.Queue()
    n = len(seeds)
    shares = [(params[k::processes], seeds[k::processes]) for k in range(processes)]
    workers = [ctx.Process(target=_independent_half, args=(config, robot, terrain, p, s,
                                                            barrier, results))
               for p, s in shares]
    for w in workers:
        w.start()
    elapsed = [results.get() for _ in workers]
    for w in workers:
        w.join()
    return n / max(elapsed)


def step_overhead(robot, terrain, config, steps: int = 2000) -> tuple[float, float]:
    """Seconds per physics step, with the controller's work and bare."""
    world = World(robot, terrain, config)
    p, c = world.p, world.client
    targets = cpg_targets(tripod_params()[None], [0], robot, terrain, config)[0]
    substeps = config.physics_hz // config.control_hz
    try:
        world.reset(perturbation(0, terrain))
        start = time.perf_counter()
        for k in range(steps // substeps):
            world.command(targets[k % len(targets)].tolist())
            for _ in range(substeps):
                p.stepSimulation(physicsClientId=c)
            p.getBasePositionAndOrientation(world.robot, physicsClientId=c)
        controlled = (time.perf_counter() - start) / steps
        world.reset(perturbation(0, terrain))
        world.command(targets[0].tolist())
        start = time.perf_counter()
        for _ in range(steps):
            p.stepSimulation(physicsClientId=c)
        bare = (time.perf_counter() - start) / steps
    finally:
        world.close()
    return controlled, bare


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rollouts", type=int, default=96)
    parser.add_argument("--duration", type=float, default=3.0)
    parser.add_argument("--repeats", type=int, default=3, help="interleaved timed batches")
    args = parser.parse_args()
    torch.set_num_threads(1)
    config = SimConfig(duration=args.duration)
    robot, terrain = PRESETS["normal"], Terrain(obstacle_height=0.02)
    params = tripod_params().repeat(args.rollouts, 1)
    params[:, 1::8] += torch.linspace(0, 1, args.rollouts)[:, None]
    seeds = list(range(args.rollouts))

    cpg_targets(params[:1], seeds[:1], robot, terrain, config)  # script the CPG first
    start = time.perf_counter()
    cpg_targets(params, seeds, robot, terrain, config)
    cpg_seconds = time.perf_counter() - start
    # Interleaved repeats, medians: the machine's speed drifts by more than the differences.
    rates: dict[str, list[float]] = {"serial": [], "one": [], "two": [], "independent": []}
    serial_ev = SerialEvaluator(config)
    with ProcessPoolEvaluator(config, workers=1) as one_ev, \
            ProcessPoolEvaluator(config, workers=2) as two_ev:
        for _ in range(args.repeats):
            rates["serial"].append(rate(serial_ev, robot, terrain, params, seeds))
            rates["one"].append(rate(one_ev, robot, terrain, params, seeds))
            rates["two"].append(rate(two_ev, robot, terrain, params, seeds))
            rates["independent"].append(independent_rate(config, robot, terrain, params, seeds))
    serial, one, two, independent = (float(np.median(v)) for v in rates.values())
    import ray

    ray_ev = RayEvaluator(config, workers=2)
    try:
        ray_rate = rate(ray_ev, robot, terrain, params, seeds)
    finally:
        ray_ev.close()
        ray.shutdown()
    controlled, bare = step_overhead(robot, terrain, config)

    steps = config.steps * config.physics_hz // config.control_hz
    print(f"{args.rollouts} rollouts of {args.duration} s ({steps} physics steps each), "
          f"normal robot, 0.02 m obstacles")
    print(f"  CPG targets of the batch (serial, in the caller): {cpg_seconds:.2f} s")
    print(f"  medians of {args.repeats} interleaved batches; 2-worker / 1-worker ratios: "
          + ", ".join(f"{t / o:.2f}" for t, o in zip(rates["two"], rates["one"])))
    print(f"  serial (this process):  {serial:6.2f} rollouts/s")
    print(f"  pool, 1 worker:         {one:6.2f} rollouts/s")
    print(f"  pool, 2 workers:        {two:6.2f} rollouts/s   ratio {two / one:.2f}x "
          f"(goal >= 1.9x)")
    print(f"  2 independent serial processes, half the batch each: {independent:6.2f} "
          f"rollouts/s   {independent / serial:.2f}x serial (the same work, no pool)")
    print(f"  ray, 2 actors:          {ray_rate:6.2f} rollouts/s   ray / pool {ray_rate / two:.2f}")
    print(f"  physics step, bare:       {1e6 * bare:7.1f} us")
    print(f"  physics step, controlled: {1e6 * controlled:7.1f} us   overhead "
          f"{100 * (controlled / bare - 1):.1f} % (goal <= 10 %)")
    print(f"  (numpy {np.__version__}, torch {torch.__version__})")


if __name__ == "__main__":
    main()
