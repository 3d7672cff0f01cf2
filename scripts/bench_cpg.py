"""Benchmark the batched torch CPG against a per-candidate numpy loop of the same RK4.

    python scripts/bench_cpg.py                        # 1024 candidates x 5 s at 120 Hz
    python scripts/bench_cpg.py --candidates 4096 --threads 2

Candidates are uniform over the paper's ranges (stiff ones included, as in a GA population).
The numpy loop integrates a subset of them one at a time and is extrapolated per
candidate-step; its float64 result is checked against torch to 1e-9 first. Both follow the
same operation order, so they agree to rounding even where the guards are active.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from dcgait.cpg import CPG, STATE_BOX, param_bounds


def _abs_pow(u: np.ndarray, k: int) -> np.ndarray:
    m = np.abs(u)
    r = np.ones_like(u)
    for _ in range(k):
        r = r * m
    return r


def numpy_rk4(cpg: CPG, params: np.ndarray, steps: int, dt: float,
              x0: np.ndarray, y0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One candidate, eqs. 1–3 with the guards of :meth:`CPG.integrate`.

    Args:
        params: ``48``; x0, y0: ``6``.

    Returns:
        ``(x, y)``, each ``(steps + 1) x 6``.
    """
    legs = params.reshape(6, 8)
    a = np.maximum(legs[:, 0], cpg.min_axis)
    b = np.maximum(legs[:, 1], cpg.min_axis)
    coupling = legs[:, 2:]
    cx, cy, n = cpg.cx, cpg.cy, cpg.n

    def field(x, y):
        u, v = (x - cx) / a, (y - cy) / b
        su, sv = u * _abs_pow(u, n - 2), v * _abs_pow(v, n - 2)
        h, h_x, h_y = su * u + sv * v, (n * su) / a, (n * sv) / b
        forcing = cpg.gamma * (1.0 - h)
        drive = np.zeros(6)
        for j in range(6):
            drive = drive + coupling[:, j] * (y[j] - cy)
        return (forcing * h_x - cpg.omega * h_y,
                cpg.omega * h_x + forcing * h_y + cpg.lam * drive)

    half, sixth = 0.5 * dt, dt / 6.0
    xs, ys = np.empty((steps + 1, 6)), np.empty((steps + 1, 6))
    xs[0], ys[0] = x, y = x0, y0
    with np.errstate(all="ignore"):  # stiff candidates overflow; the guards catch it
        for t in range(steps):
            k1x, k1y = field(x, y)
            k2x, k2y = field(x + half * k1x, y + half * k1y)
            k3x, k3y = field(x + half * k2x, y + half * k2y)
            k4x, k4y = field(x + dt * k3x, y + dt * k3y)
            x = x + sixth * (k1x + 2.0 * k2x + 2.0 * k3x + k4x)
            y = y + sixth * (k1y + 2.0 * k2y + 2.0 * k3y + k4y)
            x = np.clip(np.where(np.isfinite(x), x, cx), cx - STATE_BOX * a, cx + STATE_BOX * a)
            y = np.clip(np.where(np.isfinite(y), y, cy), cy - STATE_BOX * b, cy + STATE_BOX * b)
            xs[t + 1], ys[t + 1] = x, y
    return xs, ys


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--candidates", type=int, default=1024)
    parser.add_argument("--seconds", type=float, default=5.0, help="simulated time per rollout")
    parser.add_argument("--rate", type=float, default=120.0, help="control rate, Hz")
    parser.add_argument("--numpy-subset", type=int, default=32,
                        help="candidates integrated by the numpy loop")
    parser.add_argument("--dtype", choices=["float32", "float64"], default="float64",
                        help="dtype of the timed torch run (the check is always float64)")
    parser.add_argument("--threads", type=int, default=1, help="torch intra-op threads")
    parser.add_argument("--script", action="store_true", help="time torch.jit.script(CPG())")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    torch.set_num_threads(args.threads)
    steps, dt = round(args.seconds * args.rate), 1.0 / args.rate
    cpg = CPG()
    model = torch.jit.script(cpg) if args.script else cpg
    lo, hi = param_bounds()
    g = torch.Generator().manual_seed(args.seed)
    params = lo + (hi - lo) * torch.rand(args.candidates, 48, generator=g, dtype=torch.float64)

    # The check: numpy and torch in float64 on the subset, from torch's default start.
    subset = params[: args.numpy_subset]
    x_ref, y_ref = cpg.integrate(subset, steps, dt)
    start = time.perf_counter()
    results = [
        numpy_rk4(cpg, p, steps, dt, x0, y0)
        for p, x0, y0 in zip(subset.numpy(), x_ref[:, 0].numpy(), y_ref[:, 0].numpy(),
                             strict=True)
    ]
    numpy_s = time.perf_counter() - start
    error = max(
        max(np.abs(xs - xr).max(), np.abs(ys - yr).max())
        for (xs, ys), xr, yr in zip(results, x_ref.numpy(), y_ref.numpy(), strict=True)
    )
    if not error <= 1e-9:
        raise SystemExit(f"numpy and torch disagree: max |difference| = {error:.3g} > 1e-9")

    batch = params.to(getattr(torch, args.dtype))
    model.integrate(batch[:8], 10, dt)  # warm-up (and TorchScript's profiling runs)
    model.integrate(batch[:8], 10, dt)
    start = time.perf_counter()
    x, y = model.integrate(batch, steps, dt)
    torch_s = time.perf_counter() - start

    torch_rate = args.candidates * steps / torch_s
    numpy_rate = args.numpy_subset * steps / numpy_s
    print(f"{args.candidates} candidates x {steps} steps (dt = 1/{args.rate:g} s), "
          f"torch {torch.__version__} {args.dtype}{' scripted' if args.script else ''}, "
          f"{torch.get_num_threads()} thread(s)")
    print(f"numpy check ({args.numpy_subset} candidates, float64): max |difference| = "
          f"{error:.2e}")
    print(f"torch batched : {torch_rate:12,.0f} candidate-steps/s ({torch_s:.2f} s)")
    print(f"numpy loop    : {numpy_rate:12,.0f} candidate-steps/s ({numpy_s:.2f} s for "
          f"{args.numpy_subset})")
    print(f"speed-up      : {torch_rate / numpy_rate:12,.1f} x")


if __name__ == "__main__":
    main()
