from __future__ import annotations

import os
import signal
import threading
import time

import pytest
import torch

from dcgait.cpg import param_bounds, tripod_params
from dcgait.evaluators import (
    ProcessPoolEvaluator,
    SerialEvaluator,
    make_evaluator,
)
from dcgait.robot import PRESETS
from dcgait.sim import SimConfig, Terrain

CONFIG = SimConfig(duration=0.5, startup=0.0)
ROBOT, TERRAIN = PRESETS["tall"], Terrain(obstacle_height=0.02)


def _batch(n: int, seed: int = 0):
    lo, hi = param_bounds()
    g = torch.Generator().manual_seed(seed)
    params = lo + torch.rand(n, 48, generator=g, dtype=torch.float64) * (hi - lo)
    params[0] = tripod_params()
    return params, [100 + i for i in range(n)]


@pytest.fixture(scope="module")
def serial_results():
    params, seeds = _batch(6)
    return SerialEvaluator(CONFIG).evaluate(ROBOT, TERRAIN, params, seeds)


def test_pool_equals_serial(serial_results):
    params, seeds = _batch(6)
    with ProcessPoolEvaluator(CONFIG, workers=2, chunk_size=2) as ev:
        assert ev.evaluate(ROBOT, TERRAIN, params, seeds) == serial_results


def test_pool_integrating_a_large_batch_in_halves_equals_serial():
    """A batch of at least 2 x workers x chunk_size rollouts is integrated in two halves, the
    second while the workers run the first; the results are the serial ones, bit for bit."""
    params, seeds = _batch(10, seed=4)
    expected = SerialEvaluator(CONFIG).evaluate(ROBOT, TERRAIN, params, seeds)
    with ProcessPoolEvaluator(CONFIG, workers=2, chunk_size=2) as ev:
        assert ev.evaluate(ROBOT, TERRAIN, params, seeds) == expected
        assert ev._tasks == 5  # 3 chunks of the first half (6 rollouts), 2 of the second


def test_ray_equals_serial(serial_results):
    pytest.importorskip("ray")
    import ray

    params, seeds = _batch(6)
    ev = make_evaluator("ray", CONFIG, workers=2, chunk_size=2)
    try:
        assert ev.evaluate(ROBOT, TERRAIN, params, seeds) == serial_results
    finally:
        ev.close()
        ray.shutdown()


def test_results_keep_input_order_and_length():
    params, seeds = _batch(3)
    results = SerialEvaluator(CONFIG, chunk_size=2).evaluate(ROBOT, TERRAIN, params, seeds)
    assert [r.seed for r in results] == seeds
    with pytest.raises(ValueError, match="3 parameter vectors but 2 seeds"):
        SerialEvaluator(CONFIG).evaluate(ROBOT, TERRAIN, params, seeds[:2])
    with pytest.raises(ValueError, match="evaluator='gpu'"):
        make_evaluator("gpu")


def test_killed_worker_is_replaced_and_nothing_is_lost():
    params, seeds = _batch(16, seed=1)
    expected = SerialEvaluator(CONFIG).evaluate(ROBOT, TERRAIN, params, seeds)
    ev = ProcessPoolEvaluator(CONFIG, workers=2, chunk_size=1)
    out = {}
    try:
        worker = threading.Thread(
            target=lambda: out.update(r=ev.evaluate(ROBOT, TERRAIN, params, seeds)))
        worker.start()
        deadline = time.monotonic() + 60
        while not ev.worker_pids() and time.monotonic() < deadline:
            time.sleep(0.01)
        time.sleep(0.5)  # let the workers start on the batch
        os.kill(ev.worker_pids()[0], signal.SIGKILL)
        worker.join(timeout=300)
        assert not worker.is_alive()
        assert ev.restarts >= 1
        assert out["r"] == expected
    finally:
        ev.close()


def test_pool_recycles_workers():
    params, seeds = _batch(4, seed=2)
    expected = SerialEvaluator(CONFIG).evaluate(ROBOT, TERRAIN, params, seeds)
    with ProcessPoolEvaluator(CONFIG, workers=1, chunk_size=1, recycle_after=3) as ev:
        first = ev.evaluate(ROBOT, TERRAIN, params, seeds)
        pids = ev.worker_pids()
        second = ev.evaluate(ROBOT, TERRAIN, params, seeds)
        assert ev.recycled == 1 and set(ev.worker_pids()).isdisjoint(pids)
    assert first == second == expected


def test_descriptors_come_with_the_rewards_of_the_same_rollouts(serial_results):
    params, seeds = _batch(6)
    with ProcessPoolEvaluator(CONFIG, workers=2, chunk_size=2) as ev:
        rewards, duty = ev.evaluate_descriptors(ROBOT, TERRAIN, params, seeds)
    assert rewards.tolist() == [r.reward for r in serial_results]
    assert duty.shape == (6, 6) and duty.dtype == torch.float64
    assert duty.tolist() == [list(r.duty_factors) for r in serial_results]
    assert ((duty >= 0) & (duty <= 1)).all() and duty[0].sum() > 0  # the tripod stands
