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
              u0: np.ndarray, v0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One candidate, eqs. 1–3 with the guards of :meth:`CPG.integrate`.

    Args:
        params: ``48``; u0, v0: ``6`` normalized initial states.

    Returns:
        ``(x, y)``, each ``(steps + 1) x 6``.
    """
    legs = params.reshape(6, 8)
    a, b, coupling = legs[:, 0], legs[:, 1], legs[:, 2:]
    n, s = cpg.n, cpg.saturation

    def field(u, v):
        su, sv = u * _abs_pow(u, n - 2), v * _abs_pow(v, n - 2)
        h, h_u, h_v = su * u + sv * v, n * su, n * sv
        forcing = cpg.gamma * (1.0 - h)
        drive = np.zeros(6)
        for j in range(6):
            drive = drive + coupling[:, j] * v[j]
        return (forcing * h_u - cpg.omega * h_v,
                cpg.omega * h_u + forcing * h_v + cpg.lam * s * np.tanh(drive / s))

    half, sixth = 0.5 * dt, dt / 6.0
    us, vs = np.empty((steps + 1, 6)), np.empty((steps + 1, 6))
    us[0], vs[0] = u, v = u0, v0
    for t in range(steps):
        k1u, k1v = field(u, v)
        k2u, k2v = field(u + half * k1u, v + half * k1v)
        k3u, k3v = field(u + half * k2u, v + half * k2v)
        k4u, k4v = field(u + dt * k3u, v + dt * k3v)
        u = u + sixth * (k1u + 2.0 * k2u + 2.0 * k3u + k4u)
        v = v + sixth * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
        u = np.clip(np.where(np.isfinite(u), u, 0.0), -STATE_BOX, STATE_BOX)
        v = np.clip(np.where(np.isfinite(v), v, 0.0), -STATE_BOX, STATE_BOX)
        us[t + 1], vs[t + 1] = u, v
    return cpg.cx + a * us, cpg.cy + b * vs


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

    # The check: numpy and torch in float64 on the subset, from random normalized starts.
    subset = params[: args.numpy_subset]
    u0 = torch.rand(len(subset), 6, generator=g, dtype=torch.float64) * 2 - 1
    v0 = torch.rand(len(subset), 6, generator=g, dtype=torch.float64) * 2 - 1
    x_ref, y_ref = cpg.integrate(subset, steps, dt, u0, v0)
    start = time.perf_counter()
    results = [numpy_rk4(cpg, p, steps, dt, u, v)
               for p, u, v in zip(subset.numpy(), u0.numpy(), v0.numpy(), strict=True)]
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
