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
    PARAM_RANGES,
    TRIPOD_K,
    TRIPODS,
    limit_cycle_period,
    pack_params,
    param_bounds,
    param_kinds,
    param_names,
    superellipse,
    tripod_params,
    unpack_params,
    validate_params,
)
from dcgait.robot import JOINT_LIMITS, SIDE_SIGN, joint_names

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


def phases(x: torch.Tensor, y: torch.Tensor, a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Oscillator phases ``atan2((y - cy)/b, (x - cx)/a)``, ``B x T x 6``."""
    return torch.atan2((y - CY) / b[:, None], (x - CX) / a[:, None])


def wrapped(angle: torch.Tensor) -> torch.Tensor:
    return torch.remainder(angle + math.pi, 2 * math.pi) - math.pi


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
@given(
    n=st.integers(2, 6),
    cx=st.floats(-2, 2),
    cy=st.floats(-2, 2),
    seed=st.integers(0, 2**16),
)
def test_gradient_of_H_matches_autograd(n, cx, cy, seed):
    g = torch.Generator().manual_seed(seed)
    x = (4 * torch.rand(3, 6, generator=g, dtype=torch.float64) - 2).requires_grad_()
    y = (4 * torch.rand(3, 6, generator=g, dtype=torch.float64) - 2).requires_grad_()
    a = 0.2 + 3 * torch.rand(3, 6, generator=g, dtype=torch.float64)
    b = 0.2 + 2 * torch.rand(3, 6, generator=g, dtype=torch.float64)
    h, h_x, h_y = superellipse(x, y, a, b, cx, cy, n)
    want = ((x - cx) / a).abs() ** n + ((y - cy) / b).abs() ** n  # eq. 3 literally
    torch.testing.assert_close(h, want, rtol=1e-12, atol=1e-12)
    auto_x, auto_y = torch.autograd.grad(want.sum(), [x, y])
    torch.testing.assert_close(h_x, auto_x, rtol=1e-10, atol=1e-12)
    torch.testing.assert_close(h_y, auto_y, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("dtype", DTYPES)
def test_vector_field_is_eqs_1_and_2(dtype):
    cpg = CPG(omega=2.5, gamma=1.7, lam=0.3, n=4, cx=CX, cy=CY)
    g = torch.Generator().manual_seed(3)
    x = torch.randn(4, 6, generator=g, dtype=dtype)
    y = torch.randn(4, 6, generator=g, dtype=dtype)
    a = 0.5 + torch.rand(4, 6, generator=g, dtype=dtype)
    b = 0.5 + torch.rand(4, 6, generator=g, dtype=dtype)
    K = torch.randn(4, 6, 6, generator=g, dtype=dtype)  # asymmetric: y_j vs y_i matters
    dx, dy = cpg.vector_field(x, y, a, b, K)
    h, h_x, h_y = superellipse(x, y, a, b, CX, CY, 4)
    coupling = torch.einsum("bij,bj->bi", K, y - CY)
    torch.testing.assert_close(dx, -2.5 * h_y + 1.7 * (1 - h) * h_x)
    torch.testing.assert_close(dy, 2.5 * h_x + 1.7 * (1 - h) * h_y + 0.3 * coupling)


def test_limit_cycle_period_closed_forms():
    assert limit_cycle_period(2.0, 0.5, 2, 3.0) == pytest.approx(math.pi * 2.0 * 0.5 / 3.0)
    # n -> infinity: the unit super-ellipse becomes the square of area 4.
    assert limit_cycle_period(1.0, 1.0, 400, 1.0) == pytest.approx(2 * 4 / 400, rel=1e-2)
    a = torch.tensor([1.0, 2.0])
    assert torch.allclose(limit_cycle_period(a, 1.0, 4, 6.0), a * limit_cycle_period(1, 1, 4, 6))


@pytest.mark.parametrize("dtype", DTYPES)
@pytest.mark.parametrize("n", [2, 4])
def test_uncoupled_oscillators_reach_H_1_with_the_predicted_period(n, dtype):
    cpg = CPG(lam=0.0, n=n, cx=CX, cy=CY)
    a = torch.tensor([[1.2, 1.5, 1.8, 2.1, 2.4, 1.4]], dtype=dtype)
    b = torch.tensor([[0.9, 1.0, 1.2, 1.4, 1.6, 1.1]], dtype=dtype)
    K = torch.full((1, 6, 6), 3.0, dtype=dtype)  # inert at lam = 0
    # Start off the cycle, inside and outside, so that convergence is what is tested.
    x0 = CX + a * torch.tensor([0.5, 1.1, 0.0, -0.6, 0.3, -1.1], dtype=dtype)
    y0 = CY + b * torch.tensor([0.0, 0.2, 0.7, -0.3, 1.1, 0.4], dtype=dtype)
    x, y = cpg.integrate(pack_params(a, b, K), 1200, DT, x0, y0)
    tail = slice(600, None)  # after a 5 s transient
    h = superellipse(x[:, tail], y[:, tail], a[:, None], b[:, None], CX, CY, n)[0]
    assert (h - 1).abs().max().item() < 1e-3
    v = (y[0, tail] - CY).double()
    for leg in range(6):
        s = v[:, leg]
        k = ((s[:-1] < 0) & (s[1:] >= 0)).nonzero().flatten()
        crossings = (k + s[k] / (s[k] - s[k + 1])) * DT  # linear interpolation
        assert len(crossings) >= 2
        measured = (crossings[-1] - crossings[0]).item() / (len(crossings) - 1)
        predicted = limit_cycle_period(a[0, leg].item(), b[0, leg].item(), n, cpg.omega)
        assert measured == pytest.approx(predicted, rel=0.05)


@pytest.mark.parametrize("dtype", DTYPES)
def test_tripod_coupling_settles_into_two_antiphase_tripods(dtype):
    """Default lam = 0.2 and n = 4, the sanity gait from 8 seeded random phases, after 25 s.

    The coupling is weak at lam = 0.2 (about 0.1 rad/s per link), hence the long run.
    """
    cpg = CPG(cx=CX, cy=CY)
    params = tripod_params(dtype).repeat(8, 1)
    a, b, _ = unpack_params(params)
    theta = 2 * math.pi * torch.rand(8, 6, generator=torch.Generator().manual_seed(4))
    x0, y0 = CX + a * torch.cos(theta), CY + b * torch.sin(theta)
    x, y = cpg.integrate(params, 3000, DT, x0, y0)
    phase = phases(x[:, -120:], y[:, -120:], a, b).double()  # the last second
    for legs in TRIPODS:
        within = wrapped(phase[..., legs] - phase[..., legs[:1]])
        assert within.abs().max().item() < 0.2
    across = wrapped(phase[..., TRIPODS[1]] - phase[..., TRIPODS[0]])
    assert (across.abs() - math.pi).abs().max().item() < 0.2


def test_rk4_is_fourth_order():
    """float64, n = 2 and gamma = 1 (smooth and far from stiff), 1 s, coupling on."""
    cpg = CPG(gamma=1.0, n=2, cx=CX, cy=CY)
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
    params[0, 0] = 0.0  # clamped to min_axis
    a, b, _ = unpack_params(params)
    a, b = a.clamp(min=cpg.min_axis), b.clamp(min=cpg.min_axis)
    x, y = cpg.integrate(params, 2, DT)
    assert x.shape == y.shape == (3, 3, 6) and x.dtype == dtype
    theta = [2 * math.pi * i / 6 for i in range(6)]
    # The ray at angle theta_i in normalized coordinates, scaled onto H = 1 (n = 4).
    r = [(math.cos(t) ** 4 + math.sin(t) ** 4) ** 0.25 for t in theta]
    cos = torch.tensor([math.cos(t) / ri for t, ri in zip(theta, r, strict=True)], dtype=dtype)
    sin = torch.tensor([math.sin(t) / ri for t, ri in zip(theta, r, strict=True)], dtype=dtype)
    torch.testing.assert_close(x[:, 0], CX + a * cos)
    torch.testing.assert_close(y[:, 0], CY + b * sin)
    h = superellipse(x[:, 0], y[:, 0], a, b, CX, CY, cpg.n)[0]
    torch.testing.assert_close(h, torch.ones_like(h))
    phase = phases(x[:, :1], y[:, :1], a, b)[:, 0].double()
    want = torch.tensor(theta, dtype=torch.float64).expand_as(phase)
    torch.testing.assert_close(wrapped(phase - want), torch.zeros_like(phase), atol=1e-5, rtol=0)
    x0, y0 = torch.full((3, 6), 0.1, dtype=dtype), torch.full((3, 6), -0.4, dtype=dtype)
    x, y = cpg.integrate(params, 2, DT, x0, y0)
    assert torch.equal(x[:, 0], x0) and torch.equal(y[:, 0], y0)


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
    a, b = a.clamp(min=cpg.min_axis)[:, None], b.clamp(min=cpg.min_axis)[:, None]
    x0 = torch.full((64, 6), 1e30, dtype=dtype)  # far outside the box at the start
    for start in [(None, None), (x0, -x0)]:
        x, y = cpg.integrate(params, 240, DT, *start)
        x, y = x[:, 1:], y[:, 1:]
        assert torch.isfinite(x).all() and torch.isfinite(y).all()
        assert ((x - CX).abs() <= 3 * a * (1 + 1e-6)).all()
        assert ((y - CY).abs() <= 3 * b * (1 + 1e-6)).all()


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
        ({"min_axis": 0.0}, "cpg.min_axis"),
        ({"omega": math.nan}, "cpg.omega"),
        ({"gamma": "3"}, "cpg.gamma"),
    ],
)
def test_cpg_rejects_bad_constants(kwargs, match):
    with pytest.raises(ValueError, match=match):
        CPG(**kwargs)


def test_default_config_matches_the_constructor():
    path = Path(__file__).resolve().parent.parent / "conf" / "cpg" / "default.yaml"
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
    assert ((forward[1:] - forward[:-1])[~lifted & (q[1:, :, 1] == 0)] <= 1e-6).all()
