"""Tests of dcgait.cpg: eqs. 1–3, RK4, guards, determinism, packing and the joint mapping."""

from __future__ import annotations

import inspect
import math
import warnings
from pathlib import Path

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from omegaconf import OmegaConf

from dcgait.cpg import (
    CPG,
    MIN_STRIDE_PERIOD,
    PARAM_RANGES,
    TRIPOD_K,
    TRIPODS,
    cycle_point,
    limit_cycle_period,
    pack_params,
    param_bounds,
    param_kinds,
    param_names,
    pattern_error,
    phases,
    stride_periods,
    superellipse,
    tripod_params,
    unpack_params,
    validate_params,
    wrap,
)
from dcgait.robot import JOINT_LIMITS, SIDE_SIGN, joint_names
from dcgait.sim import Terrain, perturbation

DTYPES = [torch.float32, torch.float64]
DT = 1 / 120  # the control rate
CX, CY = 0.3, -0.2  # non-zero offsets, so that a derivative ignoring them fails


def random_params(batch: int, dtype: torch.dtype, seed: int) -> torch.Tensor:
    """``batch x 48`` uniform over the paper's ranges."""
    g = torch.Generator().manual_seed(seed)
    lo, hi = param_bounds(dtype)
    return lo + (hi - lo) * torch.rand(batch, 48, generator=g, dtype=dtype)


def scripted(cpg: CPG) -> torch.jit.ScriptModule:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # TorchScript is deprecated but is the robot's format
        return torch.jit.script(cpg)


# --- parameter vector -------------------------------------------------------------------------


def test_param_names_kinds_and_bounds():
    names, kinds = param_names(), param_kinds()
    assert len(names) == len(kinds) == 48 == len(set(names))
    assert names[:10] == ["a0", "b0", "k0_0", "k0_1", "k0_2", "k0_3", "k0_4", "k0_5", "a1", "b1"]
    assert names[-1] == "k5_5"
    assert kinds[:10] == [0, 1, 2, 2, 2, 2, 2, 2, 0, 1]
    lo, hi = param_bounds(torch.float32)
    assert lo.dtype == torch.float32 and lo.shape == hi.shape == (48,)
    kind_names = list(PARAM_RANGES)
    for i, (name, kind) in enumerate(zip(names, kinds, strict=True)):
        assert name[0] == kind_names[kind]
        assert (lo[i].item(), hi[i].item()) == PARAM_RANGES[kind_names[kind]]


@pytest.mark.parametrize("dtype", DTYPES)
def test_pack_unpack_round_trip(dtype):
    g = torch.Generator().manual_seed(0)
    a, b = torch.rand(5, 6, generator=g, dtype=dtype), torch.rand(5, 6, generator=g, dtype=dtype)
    K = torch.randn(5, 6, 6, generator=g, dtype=dtype)
    params = pack_params(a, b, K)
    assert params.shape == (5, 48) and params.dtype == dtype
    for i in range(6):  # leg i occupies params[:, 8i:8i+8] as a_i, b_i, K[i, 0..5]
        assert torch.equal(params[:, 8 * i], a[:, i])
        assert torch.equal(params[:, 8 * i + 1], b[:, i])
        assert torch.equal(params[:, 8 * i + 2 : 8 * i + 8], K[:, i])
    for got, want in zip(unpack_params(params), (a, b, K), strict=True):
        assert torch.equal(got, want)
    assert torch.equal(pack_params(*unpack_params(params)), params)


def test_pack_params_rejects_mismatched_shapes():
    with pytest.raises(ValueError, match="B x 6 x 6"):
        pack_params(torch.zeros(2, 6), torch.zeros(2, 6), torch.zeros(2, 6, 5))
    with pytest.raises(ValueError, match="B x 6"):
        pack_params(torch.zeros(2, 5), torch.zeros(2, 5), torch.zeros(2, 5, 6))


def test_validate_params_accepts_the_closed_ranges():
    lo, hi = param_bounds()
    validate_params(lo)
    validate_params(torch.stack([lo, hi, tripod_params()]))
    validate_params(random_params(4, torch.float32, seed=1))


@pytest.mark.parametrize(
    ("index", "value", "message"),
    [
        (9, 7.0, r"^params\[9\] \(b1\) = 7.0 is outside \[0.0, 2.5\]$"),
        (0, -0.1, r"^params\[0\] \(a0\) = -0.1 is outside \[0.0, 4.5\]$"),
        (47, 3.6, r"^params\[47\] \(k5_5\) = 3.6 is outside \[-3.5, 3.5\]$"),
        (3, math.nan, r"^params\[3\] \(k0_1\) = nan is not finite$"),
        (16, math.inf, r"^params\[16\] \(a2\) = inf is not finite$"),
    ],
)
def test_validate_params_names_the_first_offender(index, value, message):
    params = tripod_params()
    params[index] = value
    if index < 40:
        params[40] = 99.0  # a later offender must not be the one reported
    with pytest.raises(ValueError, match=message):
        validate_params(params)


def test_validate_params_batch_and_shape():
    params = tripod_params().repeat(3, 1)
    params[2, 9] = 7.0
    with pytest.raises(ValueError, match=r"^params\[2, 9\] \(b1\) = 7.0 is outside"):
        validate_params(params)
    for shape in [(47,), (2, 47), (2, 2, 48), ()]:
        with pytest.raises(ValueError, match="expected shape 48 or B x 48"):
            validate_params(torch.zeros(shape))


def test_tripod_coupling_and_sanity_gait():
    K = torch.tensor(TRIPOD_K)
    tripod_of = {leg: t for t, legs in enumerate(TRIPODS) for leg in legs}
    assert sorted(tripod_of) == list(range(6))
    for i in range(6):
        for j in range(6):
            want = 0.0 if i == j else (1.0 if tripod_of[i] == tripod_of[j] else -1.0)
            assert K[i, j].item() == want
    a, b, coupling = unpack_params(tripod_params(torch.float32))
    assert a.dtype == torch.float32
    assert torch.equal(a, torch.full((6,), 3.0)) and torch.equal(b, torch.full((6,), 0.6))
    assert torch.equal(coupling, K)


# --- equations 1-3 ----------------------------------------------------------------------------


@settings(max_examples=30, deadline=None)
@given(n=st.integers(2, 6), seed=st.integers(0, 2**16))
def test_gradient_of_H_matches_autograd(n, seed):
    g = torch.Generator().manual_seed(seed)
    u = (4 * torch.rand(3, 6, generator=g, dtype=torch.float64) - 2).requires_grad_()
    v = (4 * torch.rand(3, 6, generator=g, dtype=torch.float64) - 2).requires_grad_()
    h, h_u, h_v = superellipse(u, v, n)
    want = u.abs() ** n + v.abs() ** n  # eq. 3 literally, in normalized coordinates
    torch.testing.assert_close(h, want, rtol=1e-12, atol=1e-12)
    auto_u, auto_v = torch.autograd.grad(want.sum(), [u, v])
    torch.testing.assert_close(h_u, auto_u, rtol=1e-10, atol=1e-12)
    torch.testing.assert_close(h_v, auto_v, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("dtype", DTYPES)
def test_vector_field_is_eqs_1_and_2(dtype):
    cpg = CPG(omega=2.5, gamma=1.7, lam=0.3, saturation=0.8, n=4, cx=CX, cy=CY)
    g = torch.Generator().manual_seed(3)
    u = torch.randn(4, 6, generator=g, dtype=dtype)
    v = torch.randn(4, 6, generator=g, dtype=dtype)
    K = torch.randn(4, 6, 6, generator=g, dtype=dtype)  # asymmetric: v_j vs v_i matters
    du, dv = cpg.vector_field(u, v, K)
    h, h_u, h_v = superellipse(u, v, 4)
    drive = torch.einsum("bij,bj->bi", K, v)
    torch.testing.assert_close(du, -2.5 * h_v + 1.7 * (1 - h) * h_u)
    torch.testing.assert_close(dv, 2.5 * h_u + 1.7 * (1 - h) * h_v
                               + 0.3 * 0.8 * torch.tanh(drive / 0.8))


def test_limit_cycle_period_closed_forms():
    assert limit_cycle_period(2, 3.0) == pytest.approx(math.pi / 3.0)
    # n -> infinity: the unit super-ellipse becomes the square of area 4.
    assert limit_cycle_period(400, 1.0) == pytest.approx(2 * 4 / 400, rel=1e-2)
    assert limit_cycle_period(4, CPG().omega) == pytest.approx(0.5, rel=1e-3)  # 2 Hz


@pytest.mark.parametrize("dtype", DTYPES)
@pytest.mark.parametrize("n", [2, 4])
def test_uncoupled_oscillators_reach_H_1_with_the_predicted_period(n, dtype):
    """Whatever the axes: the period depends on n and omega alone."""
    cpg = CPG(lam=0.0, n=n, cx=CX, cy=CY)
    a = torch.tensor([[0.0, 0.2, 1.8, 2.1, 4.5, 1.4]], dtype=dtype)
    b = torch.tensor([[0.9, 0.0, 0.1, 1.4, 2.5, 1.1]], dtype=dtype)
    K = torch.full((1, 6, 6), 3.0, dtype=dtype)  # inert at lam = 0
    # Start off the cycle, inside and outside, so that convergence is what is tested.
    u0 = torch.tensor([[0.5, 1.1, 0.0, -0.6, 0.3, -1.1]], dtype=dtype)
    v0 = torch.tensor([[0.0, 0.2, 0.7, -0.3, 1.1, 0.4]], dtype=dtype)
    x, y = cpg.integrate(pack_params(a, b, K), 1200, DT, u0, v0)
    tail = slice(600, None)  # after a 5 s transient
    legs = [i for i in range(6) if a[0, i] > 0 and b[0, i] > 0]
    u = (x[:, tail, legs] - CX) / a[:, None, legs]
    v = (y[:, tail, legs] - CY) / b[:, None, legs]
    h = superellipse(u, v, n)[0]
    assert (h - 1).abs().max().item() < 1e-3
    assert torch.equal(x[0, :, 0], torch.full_like(x[0, :, 0], CX))  # a = 0: never swings
    assert torch.equal(y[0, :, 1], torch.full_like(y[0, :, 1], CY))  # b = 0: never lifts
    for leg in range(len(legs)):
        s = v[0, :, leg].double()
        k = ((s[:-1] < 0) & (s[1:] >= 0)).nonzero().flatten()
        crossings = (k + s[k] / (s[k] - s[k + 1])) * DT  # linear interpolation
        assert len(crossings) >= 2
        measured = (crossings[-1] - crossings[0]).item() / (len(crossings) - 1)
        assert measured == pytest.approx(limit_cycle_period(n, cpg.omega), rel=0.05)


def random_starts(seeds: range, n: int = 4) -> tuple[torch.Tensor, torch.Tensor]:
    """The simulator's seeded initial states: every phase uniform on its cycle."""
    start = torch.tensor([[cycle_point(t, n) for t in perturbation(s, Terrain()).phase]
                          for s in seeds], dtype=torch.float64)
    return start[..., 0], start[..., 1]


def fraction_locked(coupling, pattern, seconds: float = 1.0, seeds=range(64)) -> float:
    """Share of random starts whose every phase relative to leg 0 is within 0.3 rad of
    ``pattern`` (``6`` radians) after ``seconds``, at the simulator's CPG rate."""
    cpg, dt = CPG(), 1 / 240
    params = pack_params(torch.full((1, 6), 3.0, dtype=torch.float64),
                         torch.full((1, 6), 0.6, dtype=torch.float64),
                         torch.tensor([coupling], dtype=torch.float64)).repeat(len(seeds), 1)
    x, y = cpg.integrate(params, round(seconds / dt), dt, *random_starts(seeds))
    error = pattern_error(x[:, -1:], y[:, -1:], params, torch.tensor(pattern))[:, 0]
    return (error < 0.3).double().mean().item()


def test_coupling_sets_the_coordination_within_a_second():
    tripod = [0.0 if leg in TRIPODS[0] else math.pi for leg in range(6)]
    assert fraction_locked(TRIPOD_K, tripod) >= 0.95
    assert fraction_locked(torch.zeros(6, 6).tolist(), tripod) <= 0.2
    # A second pattern: the left legs in phase, the right legs in anti-phase to them.
    sides = [[0.0 if i == j else (1.0 if (i < 3) == (j < 3) else -1.0) for j in range(6)]
             for i in range(6)]
    side_pattern = [0.0] * 3 + [math.pi] * 3
    assert fraction_locked(sides, side_pattern) >= 0.95
    assert fraction_locked(sides, tripod) <= 0.05


def test_no_coupling_in_the_ranges_strides_faster_than_the_bound():
    """1,000 uniform parameter vectors from random phases, 3 s at the simulator's CPG rate."""
    params = random_params(1000, torch.float64, seed=21)
    cpg, dt = CPG(), 1 / 240
    x, y = cpg.integrate(params, 720, dt, *random_starts(range(1000)))
    strides = stride_periods(cpg_state(x, y, params)[1], dt)
    durations = [d for legs in strides for leg in legs for d in leg]
    assert len(durations) > 1000 * 6 * 3  # most legs step, ~2 Hz
    assert min(durations) >= MIN_STRIDE_PERIOD


def cpg_state(x, y, params):
    """Normalized ``(u, v)`` of a trajectory (axes set to 1 where they are 0)."""
    a, b, _ = unpack_params(params)
    one = torch.ones_like(a)
    a, b = torch.where(a > 0, a, one).unsqueeze(1), torch.where(b > 0, b, one).unsqueeze(1)
    return (x - CPG().cx) / a, (y - CPG().cy) / b


@pytest.mark.parametrize("kind", ["a", "b"])
def test_adjacent_levels_of_every_axis_are_different_gaits(kind):
    cpg = CPG()
    levels = torch.linspace(*PARAM_RANGES[kind], 21, dtype=torch.float64)
    params = tripod_params().repeat(21, 1)
    params[:, (0 if kind == "a" else 1)::8] = levels[:, None]
    x, y = cpg.integrate(params, 240, DT)
    q = cpg.joint_targets(x, y)
    step = (q[1:] - q[:-1]).abs().amax(dim=(1, 2))  # each level against the next
    assert (step > 0.02).all(), step  # radians of coxa swing or femur lift


def test_rk4_is_fourth_order():
    """float64, n = 2, gamma = 1 and lam = 0.5 (smooth, inside the state box), 1 s."""
    cpg = CPG(gamma=1.0, lam=0.5, n=2, cx=CX, cy=CY)
    g = torch.Generator().manual_seed(1)
    a = 1.5 + 1.5 * torch.rand(1, 6, generator=g, dtype=torch.float64)
    b = 0.8 + 0.7 * torch.rand(1, 6, generator=g, dtype=torch.float64)
    K = 2 * torch.rand(1, 6, 6, generator=g, dtype=torch.float64) - 1
    params = pack_params(a, b, K)

    def final_state(steps: int) -> torch.Tensor:
        x, y = cpg.integrate(params, steps, 1.0 / steps)
        return torch.cat([x[:, -1], y[:, -1]], dim=-1)

    reference = final_state(960)
    errors = [(final_state(m) - reference).abs().max().item() for m in (30, 60, 120)]
    for coarse, fine in zip(errors[:-1], errors[1:], strict=True):
        assert 12 <= coarse / fine <= 20


@pytest.mark.parametrize("dtype", DTYPES)
def test_default_initial_state_and_override(dtype):
    cpg = CPG(cx=CX, cy=CY)
    params = random_params(3, dtype, seed=5)
    params[0, 0] = 0.0  # a leg that does not swing
    a, b, _ = unpack_params(params)
    x, y = cpg.integrate(params, 2, DT)
    assert x.shape == y.shape == (3, 3, 6) and x.dtype == dtype
    theta = [2 * math.pi * i / 6 for i in range(6)]
    point = torch.tensor([cycle_point(t, 4) for t in theta], dtype=dtype)
    torch.testing.assert_close(x[:, 0], CX + a * point[:, 0])
    torch.testing.assert_close(y[:, 0], CY + b * point[:, 1])
    h = superellipse(point[:, 0], point[:, 1], cpg.n)[0]
    torch.testing.assert_close(h, torch.ones_like(h))
    phase = phases(x[1:, :1], y[1:, :1], params[1:], CX, CY)[:, 0].double()
    want = torch.tensor(theta, dtype=torch.float64).expand_as(phase)
    torch.testing.assert_close(wrap(phase - want), torch.zeros_like(phase), atol=1e-5, rtol=0)
    u0, v0 = torch.full((3, 6), 0.1, dtype=dtype), torch.full((3, 6), -0.4, dtype=dtype)
    x, y = cpg.integrate(params, 2, DT, u0, v0)
    assert torch.equal(x[:, 0], CX + a * u0) and torch.equal(y[:, 0], CY + b * v0)


@pytest.mark.parametrize("dtype", DTYPES)
@pytest.mark.parametrize("n", [4, 7])  # torch.pow's vectorized kernel differs at n = 7
def test_one_candidate_alone_equals_it_inside_a_batch_bit_for_bit(n, dtype):
    params = random_params(37, dtype, seed=6)
    params[5, :2] = 0.0  # a = b = 0: the guards must be batch-invariant too
    cpg = CPG(n=n, cx=CX, cy=CY)
    x, y = cpg.integrate(params, 240, DT)
    for i in (0, 5, 17, 36):
        xi, yi = cpg.integrate(params[i : i + 1], 240, DT)
        assert torch.equal(xi[0], x[i]) and torch.equal(yi[0], y[i])


@pytest.mark.parametrize("dtype", DTYPES)
@pytest.mark.parametrize("gamma", [3.0, 40.0])
def test_output_is_bounded_for_any_parameters_in_the_ranges(dtype, gamma):
    params = random_params(64, dtype, seed=7)
    lo, hi = param_bounds(dtype)
    params[:4] = torch.stack([lo, hi, lo, hi])  # a = b = 0, and the extreme corners
    params[2, 0::8] = hi[0::8]  # huge a with b = 0
    cpg = CPG(gamma=gamma, cx=CX, cy=CY)
    a, b, _ = unpack_params(params)
    a, b = a[:, None], b[:, None]
    x0 = torch.full((64, 6), 1e30, dtype=dtype)  # far outside the box at the start
    for start in [(None, None), (x0, -x0)]:
        x, y = cpg.integrate(params, 240, DT, *start)
        x, y = x[:, 1:], y[:, 1:]
        assert torch.isfinite(x).all() and torch.isfinite(y).all()
        assert ((x - CX).abs() <= 1.5 * a * (1 + 1e-6)).all()
        assert ((y - CY).abs() <= 1.5 * b * (1 + 1e-6)).all()


# --- module, TorchScript and configuration ----------------------------------------------------


@pytest.mark.parametrize("dtype", DTYPES)
def test_scripted_module_equals_eager(dtype):
    cpg = CPG(cx=CX, cy=CY)
    script = scripted(cpg)
    params = torch.cat([tripod_params(dtype)[None], random_params(7, dtype, seed=8)])
    x, y = cpg.integrate(params, 240, DT)
    xs, ys = script.integrate(params, 240, DT)
    torch.testing.assert_close(xs, x, rtol=0, atol=1e-6)
    torch.testing.assert_close(ys, y, rtol=0, atol=1e-6)
    torch.testing.assert_close(script(params, 240, DT)[0], x, rtol=0, atol=1e-6)
    torch.testing.assert_close(script.joint_targets(x, y), cpg.joint_targets(x, y), rtol=0,
                               atol=1e-6)


def test_integrate_rejects_bad_arguments():
    cpg = CPG()
    with pytest.raises(ValueError, match="B x 48"):
        cpg.integrate(torch.zeros(48), 10, DT)
    with pytest.raises(ValueError, match="dt > 0"):
        cpg.integrate(tripod_params()[None], 10, 0.0)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"n": 2.5}, "cpg.n"),
        ({"n": 1}, "cpg.n"),
        ({"n": True}, "cpg.n"),
        ({"saturation": 0.0}, "cpg.saturation"),
        ({"omega": -1.0}, "cpg.omega"),
        ({"omega": math.nan}, "cpg.omega"),
        ({"gamma": "3"}, "cpg.gamma"),
    ],
)
def test_cpg_rejects_bad_constants(kwargs, match):
    with pytest.raises(ValueError, match=match):
        CPG(**kwargs)


def test_default_config_matches_the_constructor():
    path = Path(__file__).resolve().parent.parent / "dcgait" / "conf" / "cpg" / "default.yaml"
    cfg = OmegaConf.to_container(OmegaConf.load(path))
    defaults = {
        name: p.default for name, p in inspect.signature(CPG).parameters.items()
    }
    assert cfg == defaults
    assert CPG(**cfg).extra_repr() == CPG().extra_repr()
    comments = [line for line in path.read_text().splitlines() if line.startswith("#")]
    for key in cfg:
        assert any(line.startswith(f"# {key}:") for line in comments), key


# --- joint targets ----------------------------------------------------------------------------


@pytest.mark.parametrize("dtype", DTYPES)
def test_joint_targets_order_signs_and_lift_dead_band(dtype):
    cpg = CPG(cx=CX, cy=CY)
    # Leg i sits 0.1 (i + 1) behind the centre (positive x) and, for odd legs, above it.
    offset = 0.1 * torch.arange(1, 7, dtype=dtype)
    above = torch.tensor([0.0, 1.0, 0.0, 1.0, 0.0, 1.0], dtype=dtype)
    x = (CX + offset).expand(2, 3, 6)
    y = (CY + above * offset - (1 - above) * 0.5).expand(2, 3, 6)
    q = cpg.joint_targets(x, y)
    assert q.shape == (2, 3, 18) and q.dtype == dtype
    names = joint_names()
    for i in range(6):
        coxa, femur, tibia = (q[..., names.index(f"leg{i}_{link}")]
                              for link in ("coxa", "femur", "tibia"))
        # Foot behind the centre: the coxa turns it backward, i.e. SIDE_SIGN * coxa < 0.
        torch.testing.assert_close(coxa, torch.full_like(coxa, -SIDE_SIGN[i] * 0.15 * offset[i]))
        torch.testing.assert_close(femur, torch.full_like(femur, 0.4 * above[i] * offset[i]))
        assert torch.equal(tibia, femur)  # the knee turns out by the lift angle again
        if not above[i]:
            assert torch.equal(femur, torch.zeros_like(femur))  # y <= cy never lifts


def test_joint_targets_are_clipped_to_the_joint_limits():
    cpg = CPG(cx=CX, cy=CY)
    x = torch.tensor([[[100.0, -100.0, 0.0, 100.0, -100.0, 0.0]]])
    y = torch.tensor([[[100.0, -100.0, CY, 100.0, 100.0, -100.0]]])
    q = cpg.joint_targets(x, y).view(6, 3)
    lo, hi = JOINT_LIMITS["coxa"]
    femur, tibia = JOINT_LIMITS["femur"][1], JOINT_LIMITS["tibia"][1]
    # Left legs (SIDE_SIGN -1) turn +x into a positive coxa angle, right legs into a negative.
    assert q[:, 0].tolist() == pytest.approx([hi, lo, -0.15 * CX, lo, hi, 0.15 * CX])
    assert q[:, 1].tolist() == pytest.approx([femur, 0.0, 0.0, femur, femur, 0.0])
    assert q[:, 2].tolist() == pytest.approx([tibia, 0.0, 0.0, tibia, tibia, 0.0])


def test_swing_half_moves_the_foot_forward_within_the_limits():
    """On the largest cycle in the ranges the targets stay inside the limits, unclipped,
    and the lifted half-cycle carries every foot forward."""
    cpg = CPG(lam=0.0, cx=CX, cy=CY)
    params = pack_params(torch.full((1, 6), 4.5), torch.full((1, 6), 2.5), torch.zeros(1, 6, 6))
    x, y = cpg.integrate(params, 240, DT)
    q = cpg.joint_targets(x, y)[0].view(-1, 6, 3)
    assert q[..., 0].abs().max().item() == pytest.approx(4.5 * 0.15, rel=1e-3)
    assert q[..., 1].max().item() == pytest.approx(2.5 * 0.4, rel=1e-3)
    assert q[..., 0].abs().max() < JOINT_LIMITS["coxa"][1]
    assert q[..., 1].max() < JOINT_LIMITS["femur"][1]
    assert torch.equal(q[..., 2], q[..., 1])  # unclipped, the tibia follows the femur
    forward = torch.tensor(SIDE_SIGN) * q[..., 0]  # foot position along +Y, up to scale
    lifted = q[1:, :, 1] > 0.05
    assert lifted.any()
    assert ((forward[1:] - forward[:-1])[lifted] > 0).all()
    stance = (q[1:, :, 1] == 0) & (q[:-1, :, 1] == 0)  # both ends of the interval on the ground
    assert ((forward[1:] - forward[:-1])[stance] <= 1e-6).all()
