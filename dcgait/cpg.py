r"""Batched super-elliptical central pattern generator (the paper's eqs. 1–3).

Each leg :math:`i` carries one oscillator. Its state is kept in coordinates normalized by the
leg's semi-axes, :math:`u_i = (x_i - c_x)/a_i`, :math:`v_i = (y_i - c_y)/b_i`, where eq. 3
reads

.. math::

    H(u, v) = |u|^n + |v|^n \qquad (3)

    \dot u_i = -\omega\,\partial_v H + \gamma\,(1 - H)\,\partial_u H \qquad (1)

    \dot v_i = \omega\,\partial_u H + \gamma\,(1 - H)\,\partial_v H
        + \lambda s \tanh\Big(\frac{1}{s}\sum_j K_{ij}\, v_j\Big) \qquad (2)

and the outputs are :math:`x_i = c_x + a_i u_i`, :math:`y_i = c_y + b_i v_i`. The
:math:`\gamma` term pulls every oscillator onto :math:`H = 1`; the :math:`\omega` term
circulates along it, counter-clockwise; positive :math:`K_{ij}` pulls legs :math:`i, j`
into phase, negative into anti-phase (:data:`TRIPOD_K`).

**Why normalized.** Written on the raw states, the paper's equations make the period
:math:`2ab\,A_n/(n\omega)` collapse with the axes (a leg with small :math:`a, b` vibrates
at tens of Hz, and :math:`a = 0` or :math:`b = 0` is undefined), and the coupling of leg
:math:`j` on leg :math:`i` scale with :math:`b_j`. Here the axes only scale the output: the
timing of every leg is the same function of :math:`K`, :math:`a_i` is the stride and
:math:`b_i` the lift, and every value in the paper's ranges is a distinct gait —
:math:`a_i = 0` is a leg that does not swing, :math:`b_i = 0` one that does not lift.

**Stepping frequency.** The uncoupled period is :math:`T = 2A_n/(n\omega)`
(:func:`limit_cycle_period`; :math:`A_n = 4\Gamma(1 + 1/n)^2/\Gamma(1 + 2/n)` is the area of
the unit super-ellipse), 0.5 s (2 Hz) at the defaults. Coupling changes the speed along the
cycle, and an unbounded drive (:math:`\lambda\sum_j K_{ij} v_j`, up to
:math:`26\lambda` in the paper's ranges) can whip a leg round in 0.2 s; the saturation
:math:`s` caps the drive at :math:`\lambda s` so that no coupling in the ranges makes a
stride shorter than :data:`MIN_STRIDE_PERIOD` (:func:`stride_periods`), while the tripod's
own drive (:math:`|\sum_j K_{ij} v_j| \le 5`) stays near the linear range.

**Coordination within a second.** With :math:`\lambda = 4` and :math:`s = 2` the tripod
coupling locks two anti-phase tripods from uniformly random starting phases within 1 s;
with :math:`\lambda = 0.2` (the public ports' value, for runs of minutes) it takes ~30 s, so
inside a rollout of seconds the gait's coordination would be the initial condition's, not
:math:`K`'s.

**Parameters** (48 per candidate, the paper's ranges in :data:`PARAM_RANGES`), leg by leg:
``a_i, b_i, K[i, 0], …, K[i, 5]``, so leg :math:`i` occupies ``params[:, 8i:8i+8]``.

**Initial state.** Unless given, oscillator :math:`i` starts on its limit cycle at phase
:math:`\theta_i = 2\pi i/6` (:func:`cycle_point`); the simulator draws every phase
uniformly per rollout seed.

**Guards.** Every step resets a non-finite state to the centre and clamps :math:`(u, v)` to
:math:`\pm` :data:`STATE_BOX`, so any parameter vector yields a bounded trajectory rather
than NaNs that would poison a batch.

**Determinism.** A candidate's trajectory is bit-identical whatever the batch size and its
position in the batch: only element-wise IEEE operations are used (powers by repeated
multiplication, the coupling sum as an explicit loop over :math:`j`), never reductions or
matrix products whose vectorized and scalar paths round differently (``torch.tanh`` is
layout-invariant on this build; the batch-invariance test checks it).

**Joint targets** (:meth:`CPG.joint_targets`), 18 per step in URDF joint order
(``leg0_coxa, leg0_femur, leg0_tibia, leg1_coxa, …``). :math:`x` falls during the upper
half-cycle, which is the lifted (swing) half, so positive :math:`x` means foot backward:

- coxa :math:`= -s_i\,S_X\,(x_i - c_x)` with :math:`s_i` = :data:`dcgait.robot.SIDE_SIGN`,
  :math:`S_X` = :data:`STRIDE_SCALE` rad per CPG unit;
- femur :math:`= S_Y\,(\max(y_i, c_y) - c_y)`, :math:`S_Y` = :data:`LIFT_SCALE`: only the
  upper half-cycle lifts the foot (a positive femur angle lifts it in our URDF);
- tibia :math:`=` femur: the knee turns outward by the femur's lift angle again, so the
  tibia swings up with the femur and the foot clears about twice the height per radian of
  lift (the femur of the paper's robots is short, ~0.02 m, so lifting it alone barely raises
  the foot). In stance both are 0, and with a vertical coxa axis the stance foot stays on the
  ground line for any coxa angle. The simulator adds the robot's nominal posture
  (:func:`dcgait.kinematics.nominal_posture`) to these targets.

The scales are fixed so that, on the limit cycle, the whole paper ranges fit inside the joint
limits (:math:`4.5\cdot0.15 = 0.675 < 0.8`, :math:`2.5\cdot0.4 = 1.0 < 1.2`); transients beyond
them are clipped to :data:`dcgait.robot.JOINT_LIMITS`.

>>> cpg = CPG()
>>> x, y = cpg.integrate(tripod_params().unsqueeze(0), steps=120, dt=1 / 120)
>>> x.shape, cpg.joint_targets(x, y).shape
(torch.Size([1, 121, 6]), torch.Size([1, 121, 18]))
"""

from __future__ import annotations

import math
from numbers import Integral, Real

import numpy as np
import torch
from torch import Tensor

from dcgait.robot import JOINT_LIMITS, NUM_LEGS, SIDE_SIGN

#: CPG parameters per candidate: each leg's axes a, b and its row of the coupling matrix K.
NUM_PARAMS = NUM_LEGS * (2 + NUM_LEGS)
#: The paper's parameter ranges (Sec. IV); :func:`param_kinds` indexes this dict's keys.
PARAM_RANGES: dict[str, tuple[float, float]] = {
    "a": (0.0, 4.5),
    "b": (0.0, 2.5),
    "k": (-3.5, 3.5),
}
_KINDS = tuple(PARAM_RANGES)

#: The two tripods in our leg order (LF, LM, LB, RF, RM, RB): {LF, LB, RM} and {LM, RF, RB}.
TRIPODS: tuple[tuple[int, ...], ...] = ((0, 2, 4), (1, 3, 5))
#: Tripod coupling: +1 within a tripod, -1 across, 0 on the diagonal.
TRIPOD_K: tuple[tuple[float, ...], ...] = (
    (0.0, -1.0, 1.0, -1.0, 1.0, -1.0),
    (-1.0, 0.0, -1.0, 1.0, -1.0, 1.0),
    (1.0, -1.0, 0.0, -1.0, 1.0, -1.0),
    (-1.0, 1.0, -1.0, 0.0, -1.0, 1.0),
    (1.0, -1.0, 1.0, -1.0, 0.0, -1.0),
    (-1.0, 1.0, -1.0, 1.0, -1.0, 0.0),
)

#: Coxa radians per CPG unit of :math:`x - c_x` (:math:`S_X`).
STRIDE_SCALE = 0.15
#: Femur radians per CPG unit of :math:`y - c_y` above the centre (:math:`S_Y`).
LIFT_SCALE = 0.4
#: The normalized state is clamped to ± this after every step.
STATE_BOX = 1.5
#: No coupling in the paper's ranges makes a stride shorter than this at the default
#: constants (seconds; 3.5 Hz): measured with :func:`stride_periods` in ``tests/test_cpg.py``.
MIN_STRIDE_PERIOD = 1.0 / 3.5


def param_names() -> list[str]:
    """The 48 parameter names in vector order: ``a0, b0, k0_0, …, k0_5, a1, …, k5_5``."""
    return [
        name
        for i in range(6)
        for name in (f"a{i}", f"b{i}", *(f"k{i}_{j}" for j in range(6)))
    ]


def param_kinds() -> list[int]:
    """The kind of each of the 48 parameters: 0 = ``a``, 1 = ``b``, 2 = ``k`` (coupling)."""
    return [0, 1, *([2] * 6)] * 6


def param_bounds(dtype: torch.dtype = torch.float64) -> tuple[Tensor, Tensor]:
    """Lower and upper bounds of the paper's ranges, each a ``48`` tensor."""
    ranges = [PARAM_RANGES[_KINDS[k]] for k in param_kinds()]
    return (
        torch.tensor([lo for lo, _ in ranges], dtype=dtype),
        torch.tensor([hi for _, hi in ranges], dtype=dtype),
    )


def validate_params(params: Tensor) -> None:
    """Check a parameter vector or batch against shape, finiteness and the paper's ranges.

    Args:
        params: ``48`` or ``B x 48``.

    Raises:
        ValueError: one line naming the first offending parameter, e.g.
            ``params[9] (b1) = 7.0 is outside [0.0, 2.5]``.
    """
    p = torch.as_tensor(params)
    if p.dim() not in (1, 2) or p.shape[-1] != NUM_PARAMS:
        raise ValueError(f"params: expected shape 48 or B x 48, got {tuple(p.shape)}")
    values = p.to(torch.float64)
    lo, hi = param_bounds()
    finite = torch.isfinite(values)
    bad = ~finite | (values < lo) | (values > hi)
    if not bool(bad.any()):
        return
    index = tuple(int(i) for i in bad.nonzero()[0])
    column = index[-1]
    where = f"params[{', '.join(map(str, index))}] ({param_names()[column]})"
    value = float(values[index])
    if not bool(finite[index]):
        raise ValueError(f"{where} = {value!r} is not finite")
    raise ValueError(
        f"{where} = {value!r} is outside [{float(lo[column])!r}, {float(hi[column])!r}]"
    )


def pack_params(a: Tensor, b: Tensor, coupling: Tensor) -> Tensor:
    """Interleave axes and coupling into parameter vectors.

    Args:
        a: ``B x 6`` horizontal semi-axes :math:`a_i`.
        b: ``B x 6`` vertical semi-axes :math:`b_i`.
        coupling: ``B x 6 x 6`` coupling matrices :math:`K`.

    Returns:
        ``B x 48``, leg by leg ``a_i, b_i, K[i, 0..5]``.
    """
    if a.shape[-1:] != (6,) or b.shape != a.shape or coupling.shape != (*a.shape, 6):
        raise ValueError(
            f"pack_params: expected a, b of shape B x 6 and K of shape B x 6 x 6, got "
            f"{tuple(a.shape)}, {tuple(b.shape)}, {tuple(coupling.shape)}"
        )
    return torch.cat([a.unsqueeze(-1), b.unsqueeze(-1), coupling], dim=-1).flatten(-2)


def unpack_params(params: Tensor) -> tuple[Tensor, Tensor, Tensor]:
    """Split parameter vectors into axes and coupling (views of ``params``).

    Args:
        params: ``B x 48``.

    Returns:
        ``(a, b, K)``: ``B x 6``, ``B x 6`` and ``B x 6 x 6``.
    """
    if params.size(-1) != 48:
        raise ValueError("params: expected 48 values per candidate (B x 48)")
    legs = params.unflatten(-1, (6, 8))
    return legs[..., 0], legs[..., 1], legs[..., 2:]


def tripod_params(dtype: torch.dtype = torch.float64) -> Tensor:
    """The hand-chosen sanity gait: ``a_i = 3``, ``b_i = 0.6``, ``K =`` :data:`TRIPOD_K`; ``48``.

    A low step (femur lift 0.24 rad) at a period of about 0.56 s: it walks on flat ground
    and is stopped by 0.05 m obstacles (the paper's Fig. 8).
    """
    ones = torch.ones(1, 6, dtype=dtype)
    return pack_params(3.0 * ones, 0.6 * ones, torch.tensor([TRIPOD_K], dtype=dtype))[0]


def limit_cycle_period(n: int, omega: float) -> float:
    """Period of one uncoupled oscillator on its limit cycle, :math:`2A_n/(n\\omega)` seconds.

    The same for every :math:`a, b` (the axes only scale the output); :math:`\\pi/\\omega`
    for ``n = 2``.
    """
    unit_area = 4.0 * math.gamma(1.0 + 1.0 / n) ** 2 / math.gamma(1.0 + 2.0 / n)
    return 2.0 * unit_area / (n * omega)


def phases(x: Tensor, y: Tensor, params: Tensor, cx: float = 0.0, cy: float = 0.0) -> Tensor:
    """Each oscillator's phase :math:`\\operatorname{atan2}(v, u)` along a trajectory.

    Args:
        x, y: ``B x T x 6`` from :meth:`CPG.integrate`.
        params: ``B x 48``; legs with a zero axis have no defined phase (NaN).

    Returns:
        ``B x T x 6`` radians in :math:`(-\\pi, \\pi]`.
    """
    a, b, _ = unpack_params(params)
    a, b = a.unsqueeze(1), b.unsqueeze(1)
    return torch.atan2((y - cy) / b, (x - cx) / a)


def wrap(angle: Tensor) -> Tensor:
    """Angles wrapped to :math:`[-\\pi, \\pi)`."""
    return torch.remainder(angle + math.pi, 2.0 * math.pi) - math.pi


def pattern_error(x: Tensor, y: Tensor, params: Tensor, pattern: Tensor, cx: float = 0.0,
                  cy: float = 0.0) -> Tensor:
    """How far a trajectory is from a coordination pattern.

    Args:
        x, y: ``B x T x 6`` from :meth:`CPG.integrate`.
        params: ``B x 48``.
        pattern: ``6`` target phases relative to leg 0 (e.g. 0 within a tripod, π across).
        cx, cy: the oscillators' centre, as for :func:`phases`.

    Returns:
        ``B x T``: the largest :math:`|\\operatorname{wrap}(\\theta_i - \\theta_0 - p_i)|`
        over the legs, radians.
    """
    phase = phases(x, y, params, cx, cy)
    target = torch.as_tensor(pattern, dtype=phase.dtype, device=phase.device)
    return wrap(phase - phase[..., :1] - target).abs().amax(dim=-1)


def stride_periods(v: Tensor, dt: float, threshold: float = 0.5) -> list[list[list[float]]]:
    """Durations of every complete stride of every leg.

    A stride starts each time the normalized lift :math:`v` rises through ``+threshold``
    after having been below ``-threshold`` (hysteresis: jitter about the centre is no step).

    Args:
        v: ``B x T x 6`` normalized lifts, :math:`(y - c_y)/b`.
        dt: seconds between samples.

    Returns:
        ``[candidate][leg]`` lists of stride durations, seconds.
    """
    out = []
    for trace in v.detach().to(torch.float64).cpu().numpy():
        legs = []
        for s in trace.T:
            # -1 below the band, +1 above, 0 inside; a stride starts where, ignoring the
            # samples inside the band, a -1 is followed by a +1.
            side = (s > threshold).astype(np.int8) - (s < -threshold).astype(np.int8)
            where = np.flatnonzero(side)
            sides = side[where]
            starts = where[1:][(sides[:-1] == -1) & (sides[1:] == 1)]
            legs.append((np.diff(starts) * dt).tolist())
        out.append(legs)
    return out


def cycle_point(theta: float, n: int) -> tuple[float, float]:
    """The point of phase ``theta`` on the unit super-ellipse :math:`|u|^n + |v|^n = 1`.

    ``(u, v) = (cos θ, sin θ) / r`` with :math:`r = (|\\cos θ|^n + |\\sin θ|^n)^{1/n}`, so that
    ``atan2(v, u) = θ``. Scalar math, so the result never depends on how a batch is laid out;
    the simulator starts oscillator ``i`` at ``cycle_point(θ_i, n)`` with a seeded uniform
    :math:`θ_i`.
    """
    cos, sin = math.cos(theta), math.sin(theta)
    radius = (abs(cos) ** n + abs(sin) ** n) ** (1.0 / n)
    return cos / radius, sin / radius


def _abs_pow(u: Tensor, k: int) -> Tensor:
    """:math:`|u|^k` by repeated multiplication (``pow`` kernels round by batch layout)."""
    m = u.abs()
    if k == 0:
        return torch.ones_like(u)
    r = m  # not 1 * m: the same bits, one kernel fewer (this runs 8 times per RK4 step)
    for _ in range(k - 1):
        r = r * m
    return r


def superellipse(u: Tensor, v: Tensor, n: int) -> tuple[Tensor, Tensor, Tensor]:
    """The shape function :math:`H` of eq. 3 in normalized coordinates, and its gradient.

    Args:
        u, v: :math:`(x - c_x)/a` and :math:`(y - c_y)/b`, any shape.
        n: shape exponent, an integer ``>= 2``.

    Returns:
        ``(H, dH/du, dH/dv)``, each of the shape of ``u``.
    """
    # sign(u) |u|^(n-1) written as u |u|^(n-2): exact for odd n too, and no sign() kernel.
    su = u * _abs_pow(u, n - 2)
    sv = v * _abs_pow(v, n - 2)
    return su * u + sv * v, n * su, n * sv


class CPG(torch.nn.Module):
    """Six coupled super-elliptical oscillators, integrated for a batch of candidates.

    Args:
        omega: phase speed :math:`\\omega`; the uncoupled period is :math:`2A_n/(n\\omega)`.
        gamma: forcing :math:`\\gamma` towards the limit cycle.
        lam: coupling strength :math:`\\lambda`.
        saturation: :math:`s`; the coupling drive is
            :math:`\\lambda s \\tanh(\\sum_j K_{ij} v_j / s)`.
        n: shape exponent, an integer ``>= 2`` (2: ellipse, 4: rounded rectangle).
        cx, cy: centre :math:`(c_x, c_y)` of every oscillator (the nominal posture).

    The constants are plain Python attributes so that ``torch.jit.script(CPG(...))`` bakes
    them in; the module has no learnable parameters and its dtype follows ``params``.
    """

    def __init__(
        self,
        omega: float = 3.708,
        gamma: float = 4.0,
        lam: float = 4.0,
        saturation: float = 2.0,
        n: int = 4,
        cx: float = 0.0,
        cy: float = 0.0,
    ) -> None:
        super().__init__()
        for name, value in (("omega", omega), ("gamma", gamma), ("lam", lam),
                            ("saturation", saturation), ("cx", cx), ("cy", cy)):
            if isinstance(value, bool) or not isinstance(value, Real) or not math.isfinite(value):
                raise ValueError(f"cpg.{name}={value!r}: expected a finite number")
        if isinstance(n, bool) or not isinstance(n, Integral) or n < 2:
            raise ValueError(f"cpg.n={n!r}: expected an integer >= 2 (powers are exact products)")
        if omega <= 0:
            raise ValueError(f"cpg.omega={omega!r}: expected > 0 (the cycle's direction is fixed)")
        if saturation <= 0:
            raise ValueError(f"cpg.saturation={saturation!r}: expected > 0")
        self.omega = float(omega)
        self.gamma = float(gamma)
        self.lam = float(lam)
        self.saturation = float(saturation)
        self.n = int(n)
        self.cx = float(cx)
        self.cy = float(cy)
        # Integers: TorchScript's torch.tensor(List[float]) rounds through float32.
        self.side_sign = [int(s) for s in SIDE_SIGN]
        self.stride_scale = STRIDE_SCALE
        self.lift_scale = LIFT_SCALE
        self.coxa_limits = JOINT_LIMITS["coxa"]
        self.femur_limits = JOINT_LIMITS["femur"]
        self.tibia_limits = JOINT_LIMITS["tibia"]
        self.state_box = STATE_BOX

    def extra_repr(self) -> str:
        return (f"omega={self.omega}, gamma={self.gamma}, lam={self.lam}, "
                f"saturation={self.saturation}, n={self.n}, cx={self.cx}, cy={self.cy}")

    def forward(
        self,
        params: Tensor,
        steps: int,
        dt: float,
        u0: Tensor | None = None,
        v0: Tensor | None = None,
    ) -> tuple[Tensor, Tensor]:
        """Same as :meth:`integrate`."""
        return self.integrate(params, steps, dt, u0, v0)

    @torch.jit.export
    def vector_field(self, u: Tensor, v: Tensor, coupling: Tensor) -> tuple[Tensor, Tensor]:
        """Right-hand side of eqs. 1–2 in normalized coordinates.

        Args:
            u, v: normalized states :math:`((x - c_x)/a, (y - c_y)/b)`, ``B x 6``.
            coupling: ``B x 6 x 6``, row ``i`` drives leg ``i``.

        Returns:
            ``(du/dt, dv/dt)``, each ``B x 6``.
        """
        return self._vector_field(u, v, [coupling[:, :, j] for j in range(6)])

    def _vector_field(self, u: Tensor, v: Tensor, columns: list[Tensor]) -> tuple[Tensor, Tensor]:
        # ``columns[j]`` is ``coupling[:, :, j]``, sliced once per integration, not per stage.
        h, h_u, h_v = superellipse(u, v, self.n)
        forcing = self.gamma * (1.0 - h)
        # An explicit loop in fixed order, not a matmul: its sums would round by batch layout.
        drive = torch.zeros_like(v)
        for j in range(6):
            drive = drive + columns[j] * v[:, j : j + 1]
        du = forcing * h_u - self.omega * h_v
        # Saturated: the coupling can pull a leg's phase, never whip it round faster than
        # lam * saturation allows (see "Stepping frequency" in the module docstring).
        dv = self.omega * h_u + forcing * h_v \
            + (self.lam * self.saturation) * torch.tanh(drive / self.saturation)
        return du, dv

    @torch.jit.export
    def integrate(
        self,
        params: Tensor,
        steps: int,
        dt: float,
        u0: Tensor | None = None,
        v0: Tensor | None = None,
    ) -> tuple[Tensor, Tensor]:
        """Integrate eqs. 1–3 with fixed-step RK4.

        Args:
            params: ``B x 48`` parameter vectors (see the module docstring); any values are
                accepted, :func:`validate_params` checks the paper's ranges.
            steps: number of RK4 steps (``>= 0``).
            dt: step, seconds (``> 0``), e.g. ``1/120`` at the control rate.
            u0, v0: optional ``B x 6`` initial normalized states; by default leg :math:`i`
                starts on its limit cycle at phase :math:`2\\pi i/6`.

        Returns:
            ``(x, y)``, each ``B x (steps + 1) x 6``: :math:`c + \\text{axis}\\cdot(u, v)`,
            index 0 the initial state. Every later :math:`(u, v)` is finite and inside
            :math:`\\pm 1.5`.
        """
        if params.dim() != 2 or params.size(1) != 48:
            raise ValueError("params: expected shape B x 48")
        if steps < 0 or not dt > 0.0:
            raise ValueError("integrate: expected steps >= 0 and dt > 0")
        a, b, coupling = unpack_params(params)
        # From a fixed 6-vector, never from the batch: the same bits whatever B is.
        phase = torch.arange(6, dtype=torch.float64, device=a.device) * (math.pi / 3.0)
        cos, sin = torch.cos(phase), torch.sin(phase)
        radius = (_abs_pow(cos, self.n) + _abs_pow(sin, self.n)) ** (1.0 / self.n)
        if u0 is None:
            u = (cos / radius).to(a.dtype).expand_as(a)
        else:
            u = u0.to(dtype=a.dtype, device=a.device).expand_as(a)
        if v0 is None:
            v = (sin / radius).to(a.dtype).expand_as(a)
        else:
            v = v0.to(dtype=a.dtype, device=a.device).expand_as(a)
        box = self.state_box
        half, sixth = 0.5 * dt, dt / 6.0
        columns = [coupling[:, :, j] for j in range(6)]
        us, vs = [u], [v]
        for _ in range(steps):
            k1u, k1v = self._vector_field(u, v, columns)
            k2u, k2v = self._vector_field(u + half * k1u, v + half * k1v, columns)
            k3u, k3v = self._vector_field(u + half * k2u, v + half * k2v, columns)
            k4u, k4v = self._vector_field(u + dt * k3u, v + dt * k3v, columns)
            u = u + sixth * (k1u + 2.0 * k2u + 2.0 * k3u + k4u)
            v = v + sixth * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
            u = torch.clamp(torch.nan_to_num(u, nan=0.0, posinf=0.0, neginf=0.0), -box, box)
            v = torch.clamp(torch.nan_to_num(v, nan=0.0, posinf=0.0, neginf=0.0), -box, box)
            us.append(u)
            vs.append(v)
        x = self.cx + a.unsqueeze(1) * torch.stack(us, dim=1)
        y = self.cy + b.unsqueeze(1) * torch.stack(vs, dim=1)
        return x, y

    @torch.jit.export
    def joint_targets(self, x: Tensor, y: Tensor) -> Tensor:
        """Map oscillator states to joint position targets (see the module docstring).

        Args:
            x, y: ``B x T x 6`` trajectories from :meth:`integrate`.

        Returns:
            ``B x T x 18`` radians in URDF joint order (``leg0_coxa, leg0_femur, leg0_tibia,
            leg1_coxa, …``), clipped to the joint limits.
        """
        side = torch.tensor(self.side_sign, dtype=x.dtype, device=x.device)
        stride = -self.stride_scale * side * (x - self.cx)
        coxa = torch.clamp(stride, self.coxa_limits[0], self.coxa_limits[1])
        lift = self.lift_scale * (torch.clamp(y, min=self.cy) - self.cy)
        femur = torch.clamp(lift, self.femur_limits[0], self.femur_limits[1])
        tibia = torch.clamp(lift, self.tibia_limits[0], self.tibia_limits[1])
        return torch.stack([coxa, femur, tibia], dim=-1).flatten(-2)
