"""Evaluate many (parameter vector, seed) rollouts of one (morphology, terrain): serially, in a
process pool, or on Ray actors — one interface, identical results.

The CPG trajectories of a batch are integrated in the caller in one batched call
(:func:`dcgait.sim.cpg_targets`; the process pool integrates a large batch in two halves,
the second while the workers run the first); workers only run physics. Each worker owns one PyBullet
DIRECT client per (morphology, terrain) it has seen and restores the saved state for every
rollout, so a result depends only on its own inputs and never on the worker that ran it.
"""

from __future__ import annotations

import logging
import os
import signal
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool

import numpy as np
import torch
from tqdm import tqdm

from .robot import Morphology
from .sim import RolloutResult, SimConfig, Terrain, World, cpg_targets

# One world per (morphology, terrain, config) in this process, created on first use (never
# before a fork, which would share a PyBullet client between processes).
_WORLDS: dict[tuple, World] = {}
_MAX_WORLDS = 8


def _world(morphology: Morphology, terrain: Terrain, config: SimConfig) -> World:
    key = (morphology, terrain, config)
    if key not in _WORLDS:
        if len(_WORLDS) >= _MAX_WORLDS:  # memory grows with every loaded world
            _WORLDS.pop(next(iter(_WORLDS))).close()
        _WORLDS[key] = World(morphology, terrain, config)
    return _WORLDS[key]


def run_chunk(morphology: Morphology, terrain: Terrain, config: SimConfig,
              targets: np.ndarray, seeds: list[int]) -> list[RolloutResult]:
    """Run rollouts of precomputed targets (``n x (steps + 1) x 18``) in this process."""
    world = _world(morphology, terrain, config)
    return [world.run(t, s) for t, s in zip(targets, seeds)]


def _init_worker() -> None:
    # One simulator per core: torch's intra-op threads would only fight over it.
    torch.set_num_threads(1)
    # Ctrl-C reaches the whole process group: the parent stops the pool, the workers must
    # not die mid-task on their own (tracebacks, leaked semaphores).
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class Evaluator:
    """Evaluate ``N`` (parameter vector, seed) pairs; subclasses choose where physics runs.

    Args:
        config: rollout settings shared by every evaluation.
        chunk_size: rollouts per task sent to a worker (small for load balance).

    Attributes:
        progress: a description: every :meth:`evaluate` then shows a progress bar (tqdm) of
            its rollouts under that name; ``None`` (default): silent.
    """

    def __init__(self, config: SimConfig | None = None, chunk_size: int = 4) -> None:
        self.config = config or SimConfig()
        self.chunk_size = max(1, int(chunk_size))
        self.progress: str | None = None
        self._bar = None

    def evaluate(self, morphology: Morphology, terrain: Terrain, params: torch.Tensor,
                 seeds: list[int]) -> list[RolloutResult]:
        """Roll out ``params`` (``N x 48``) under ``seeds`` (``N``); results in input order."""
        params = torch.as_tensor(params, dtype=torch.float64)
        seeds = [int(s) for s in seeds]
        if not seeds:
            return []
        with tqdm(total=len(seeds), desc=self.progress, unit="rollout", leave=False,
                  disable=self.progress is None) as self._bar:
            results = self._evaluate(morphology, terrain, params, seeds)
        self._bar = None
        return [r for chunk in results for r in chunk]

    def evaluate_descriptors(self, morphology: Morphology, terrain: Terrain,
                             params: torch.Tensor, seeds: list[int],
                             ) -> tuple[torch.Tensor, torch.Tensor]:
        """Rewards and behavior descriptors of the same rollouts as :meth:`evaluate`.

        Returns:
            ``rewards`` (``N`` float64, eq. 4) and ``duty_factors`` (``N x 6`` float64, legs
            LF, LM, LB, RF, RM, RB: :attr:`~dcgait.sim.RolloutResult.duty_factors`), one row
            per (parameter vector, seed), in input order.
        """
        results = self.evaluate(morphology, terrain, params, seeds)
        rewards = torch.tensor([r.reward for r in results], dtype=torch.float64)
        duty = torch.tensor([r.duty_factors for r in results], dtype=torch.float64)
        return rewards, duty.reshape(len(results), 6)

    def _evaluate(self, morphology, terrain, params, seeds) -> list[list[RolloutResult]]:
        return self._run(morphology, terrain, self._chunks(morphology, terrain, params, seeds))

    def _chunks(self, morphology, terrain, params, seeds) -> list[tuple]:
        """The batch's joint targets in one CPG integration, cut into ``chunk_size`` tasks."""
        targets = cpg_targets(params, seeds, morphology, terrain, self.config)
        return [(targets[i:i + self.chunk_size], seeds[i:i + self.chunk_size])
                for i in range(0, len(seeds), self.chunk_size)]

    def _done(self, chunk: list) -> list:
        """Count a finished chunk on the progress bar; returns it."""
        if self._bar is not None:
            self._bar.update(len(chunk))
        return chunk

    def _run(self, morphology, terrain, chunks) -> list[list[RolloutResult]]:
        raise NotImplementedError

    def close(self) -> None:
        """Release workers (a no-op where there are none)."""

    def __enter__(self) -> Evaluator:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class SerialEvaluator(Evaluator):
    """Everything in this process."""

    def _run(self, morphology, terrain, chunks):
        return [self._done(run_chunk(morphology, terrain, self.config, t, s)) for t, s in chunks]


class ProcessPoolEvaluator(Evaluator):
    """A pool of worker processes, each with its own simulator.

    Args:
        workers: processes (default: the CPU count).
        recycle_after: tasks per worker after which the pool is replaced (between batches),
            which bounds the memory PyBullet accumulates over many loads. (Not the executor's
            ``max_tasks_per_child``, which deadlocks on CPython 3.11.)
        max_retries: how many times a batch is resubmitted after workers died.

    A worker that dies (e.g. SIGKILL) breaks the pool; the pool is rebuilt and every chunk
    that had not returned is resubmitted. Rollouts are deterministic, so the batch completes
    with the same results as if nothing had happened.
    """

    def __init__(self, config: SimConfig | None = None, workers: int | None = None,
                 chunk_size: int = 4, recycle_after: int = 200, max_retries: int = 3) -> None:
        super().__init__(config, chunk_size)
        self.workers = int(workers or os.cpu_count() or 1)
        self.recycle_after = int(recycle_after)
        self.max_retries = int(max_retries)
        self.restarts = 0  # pools rebuilt after a worker died
        self.recycled = 0  # pools replaced after recycle_after tasks per worker
        self._tasks = 0  # submitted to the current pool
        self._pool: ProcessPoolExecutor | None = None

    def _executor(self, recycle: bool = True) -> ProcessPoolExecutor:
        if recycle and self._pool is not None and \
                self._tasks >= self.recycle_after * self.workers:
            self.close()
            self.recycled += 1
        if self._pool is None:
            import multiprocessing as mp

            self._pool = ProcessPoolExecutor(self.workers, mp_context=mp.get_context("spawn"),
                                             initializer=_init_worker)
            self._tasks = 0
        return self._pool

    def worker_pids(self) -> list[int]:
        """PIDs of the live workers (for monitoring, and for the recovery test)."""
        return [] if self._pool is None else list(self._pool._processes or {})

    def _evaluate(self, morphology, terrain, params, seeds):
        # The CPG integration costs about the same for any batch size; for a large batch,
        # integrate its first half, let the workers start on it, then integrate the second
        # half meanwhile (a row's targets do not depend on the batch it is integrated in).
        half = -(-len(seeds) // (2 * self.chunk_size)) * self.chunk_size
        if len(seeds) < 2 * self.workers * self.chunk_size:
            return super()._evaluate(morphology, terrain, params, seeds)
        first = self._chunks(morphology, terrain, params[:half], seeds[:half])
        submitted = self._submit(morphology, terrain, first, range(len(first)))
        rest = self._chunks(morphology, terrain, params[half:], seeds[half:])
        chunks = first + rest
        # the same pool: replacing it now would cancel the first half
        submitted |= self._submit(morphology, terrain, chunks, range(len(first), len(chunks)),
                                  recycle=False)
        return self._run(morphology, terrain, chunks, submitted)

    def _submit(self, morphology, terrain, chunks, indices, recycle: bool = True) -> dict:
        pool = self._executor(recycle)
        futures = {pool.submit(run_chunk, morphology, terrain, self.config, *chunks[i]): i
                   for i in indices}
        self._tasks += len(futures)
        return futures

    def _run(self, morphology, terrain, chunks, submitted: dict | None = None):
        results: list[list[RolloutResult] | None] = [None] * len(chunks)
        for _attempt in range(self.max_retries + 1):
            pending = [i for i, r in enumerate(results) if r is None]
            if not pending:
                break
            futures = submitted if submitted is not None else self._submit(
                morphology, terrain, chunks, pending)
            submitted = None
            broken = False
            for future in as_completed(futures):
                try:
                    results[futures[future]] = self._done(future.result())
                except BrokenProcessPool:
                    broken = True
            if broken:
                self._pool.shutdown(wait=False, cancel_futures=True)
                self._pool = None
                self.restarts += 1
        missing = [i for i, r in enumerate(results) if r is None]
        if missing:
            raise RuntimeError(f"{len(missing)} chunks failed after {self.max_retries} retries "
                               f"of a broken process pool")
        return results

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


class RayEvaluator(Evaluator):
    """Ray actors, each owning a simulator; chunks are load-balanced with ``ActorPool``.

    Args:
        workers: actors (default: the CPUs Ray reports).
        address: ``None`` starts a local Ray instance of its own (even if another one runs
            on this machine); ``"auto"`` joins the running one, ``"ray://host:port"`` a
            cluster.
    """

    def __init__(self, config: SimConfig | None = None, workers: int | None = None,
                 chunk_size: int = 4, address: str | None = None) -> None:
        super().__init__(config, chunk_size)
        import ray

        if not ray.is_initialized():
            # "local" starts a private instance even when another one runs on this machine
            # (plain ray.init() would join that one and then refuse num_cpus).
            kwargs = {"address": address} if address else {
                "address": "local", "num_cpus": workers or os.cpu_count()}
            ray.init(include_dashboard=False, log_to_driver=False, **kwargs)
            logging.getLogger(__name__).info(
                "ray: joined the cluster at %s" if address else
                "ray: started a local instance with %s CPUs", address or kwargs["num_cpus"])
        self.workers = int(workers or ray.cluster_resources().get("CPU", 1))

        @ray.remote(num_cpus=1)
        class _Simulator:
            def __init__(self):
                _init_worker()

            def run(self, morphology, terrain, config, targets, seeds):
                return run_chunk(morphology, terrain, config, targets, seeds)

        self._actors = [_Simulator.remote() for _ in range(self.workers)]

    def _run(self, morphology, terrain, chunks):
        from ray.util import ActorPool

        pool = ActorPool(self._actors)
        return [self._done(chunk) for chunk in pool.map(
            lambda actor, c: actor.run.remote(morphology, terrain, self.config, *c), chunks)]

    def close(self) -> None:
        import ray

        for actor in self._actors:
            ray.kill(actor)
        self._actors = []


def make_evaluator(kind: str, config: SimConfig | None = None, **kwargs) -> Evaluator:
    """``serial``, ``pool`` or ``ray`` (Hydra's ``evaluator=…`` group)."""
    kinds = {"serial": SerialEvaluator, "pool": ProcessPoolEvaluator, "ray": RayEvaluator}
    if kind not in kinds:
        raise ValueError(f"evaluator={kind!r}: choose one of {sorted(kinds)}")
    return kinds[kind](config, **kwargs)
