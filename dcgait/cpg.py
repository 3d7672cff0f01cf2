r"""Batched super-elliptical central pattern generator (the paper's eqs. 1–3).

Each leg :math:`i` carries one oscillator with state :math:`(x_i, y_i)`:

.. math::

    H_i(x, y) &= \left|\frac{x - c_x}{a_i}\right|^n + \left|\frac{y - c_y}{b_i}\right|^n
        \qquad (3)

    \dot x_i &= -\omega\,\partial_y H_i + \gamma\,(1 - H_i)\,\partial_x H_i \qquad (1)

    \dot y_i &= \omega\,\partial_x H_i + \gamma\,(1 - H_i)\,\partial_y H_i
        + \lambda \sum_j K_{ij}\,(y_j - c_y) \qquad (2)

The :math:`\gamma` term pulls every oscillator onto its super-ellipse :math:`H_i = 1`; the
:math:`\omega` term circulates along it, counter-clockwise in :math:`(x, y)` for
:math:`\omega > 0`; the coupling acts on the *other* legs' :math:`y_j` measured from
:math:`c_y`. Positive :math:`K_{ij}` pulls legs :math:`i, j` into phase, negative into
anti-phase (:data:`TRIPOD_K`).

**Period.** On :math:`H = 1` (and :math:`\lambda = 0`) the flow is Hamiltonian-like,
:math:`\dot x = -\omega H_y,\ \dot y = \omega H_x`, so the period is
:math:`T = \frac{1}{\omega}\,\frac{dA}{dh}\big|_{h=1}` where :math:`A(h) = h^{2/n}\,ab\,A_n`
is the area of :math:`\{H \le h\}` and :math:`A_n = 4\,\Gamma(1 + 1/n)^2 / \Gamma(1 + 2/n)` the
area of the unit super-ellipse: :math:`T = 2ab\,A_n / (n\omega)`; for :math:`n = 2`,
:math:`T = \pi ab/\omega` (:func:`limit_cycle_period`).

**Parameters** (48 per candidate, the paper's ranges in :data:`PARAM_RANGES`), leg by leg:
``a_i, b_i, K[i, 0], …, K[i, 5]``, so leg :math:`i` occupies ``params[:, 8i:8i+8]``.

**Initial state.** Unless given, oscillator :math:`i` starts on its limit cycle at phase
:math:`\theta_i = 2\pi i/6`, i.e. where the ray of angle :math:`\theta_i` in normalized
coordinates meets :math:`H_i = 1`:
:math:`x_i = c_x + a_i\cos\theta_i / r_i,\ y_i = c_y + b_i\sin\theta_i / r_i` with
:math:`r_i = (|\cos\theta_i|^n + |\sin\theta_i|^n)^{1/n}` (:math:`r_i = 1` for :math:`n = 2`),
so that :math:`\operatorname{atan2}((y_i - c_y)/b_i, (x_i - c_x)/a_i) = \theta_i`. The phases
are distinct because a symmetric network started in sync stays in sync for ever, which would
hide what the coupling does. (For :data:`TRIPOD_K` they lie close to the unstable splay state,
so a tripod settles only after ~30 s at :math:`\lambda = 0.2`; simulators add seeded noise.)

**Guards.** :math:`H` is undefined at :math:`a = 0` or :math:`b = 0`, both inside the paper's
ranges, so the axes are clamped below at ``min_axis`` = 0.5. The floor is set by the
integration, not by the physics: the period :math:`2ab\,A_n/(n\omega)` shrinks with the
axes (0.077 s at :math:`a = b = 0.5`, 0.8 ms at 0.05), and below ~0.5 no fixed step the
simulator can afford follows the cycle. Measured on 128 uniform candidates against a
64x finer reference: with ``min_axis`` 0.5 and RK4 at 480 Hz (4 steps per 120 Hz control
period, as :mod:`dcgait.sim` integrates) no trajectory deviates by more than 0.2 axes; at
120 Hz 37 % do, and with ``min_axis`` 0.05 62 % still do at 480 Hz — their outputs flip
between extremes every step, which a GA happily exploits as "vibration gaits". The exact
flow never leaves :math:`c \pm 1.5\cdot\text{axis}` on those candidates; as a last line
of defence every step resets non-finite states to the centre and clamps to that box, so any
parameter vector yields a bounded trajectory rather than NaNs that would poison a batch.

**Determinism.** A candidate's trajectory is bit-identical whatever the batch size and its
position in the batch: only element-wise IEEE operations are used (powers by repeated
multiplication, the coupling sum as an explicit loop over :math:`j`), never reductions or
transcendental kernels whose vectorized and scalar paths round differently.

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
  (:func:`dcgait.robot.nominal_posture`) to these targets.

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

import torch
from torch import Tensor

from dcgait.robot import JOINT_LIMITS, SIDE_SIGN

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
#: The state is clamped to the centre ± this many axes after every step.
STATE_BOX = 1.5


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
    if p.dim() not in (1, 2) or p.shape[-1] != 48:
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


def limit_cycle_period(
    a: float | Tensor, b: float | Tensor, n: int, omega: float
) -> float | Tensor:
    """Period of one uncoupled oscillator on its limit cycle, :math:`2ab\\,A_n/(n\\omega)`.

    Args:
        a, b: semi-axes (floats or tensors of any shape).
        n: shape exponent.
        omega: phase speed :math:`\\omega`.

    Returns:
        Seconds, of the shape of ``a * b``; :math:`\\pi ab/\\omega` for ``n = 2``.
    """
    unit_area = 4.0 * math.gamma(1.0 + 1.0 / n) ** 2 / math.gamma(1.0 + 2.0 / n)
    return 2.0 * a * b * unit_area / (n * omega)


def cycle_point(theta: float, n: int) -> tuple[float, float]:
    """The point of phase ``theta`` on the unit super-ellipse :math:`|u|^n + |v|^n = 1`.

    ``(u, v) = (cos θ, sin θ) / r`` with :math:`r = (|\\cos θ|^n + |\\sin θ|^n)^{1/n}`, so that
    ``atan2(v, u) = θ``. Scalar math, so the result never depends on how a batch is laid out;
    the simulator starts each oscillator at ``c + axis * cycle_point(θ_i + noise, n)``.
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


def superellipse(
    x: Tensor, y: Tensor, a: Tensor, b: Tensor, cx: float, cy: float, n: int
) -> tuple[Tensor, Tensor, Tensor]:
    """The shape function :math:`H` of eq. 3 and its gradient, offsets included.

    Args:
        x, y: oscillator states, ``B x 6``.
        a, b: semi-axes, ``B x 6`` (positive).
        cx, cy: centre :math:`(c_x, c_y)`.
        n: shape exponent, an integer ``>= 2``.

    Returns:
        ``(H, dH/dx, dH/dy)``, each ``B x 6``.
    """
    u = (x - cx) / a
    v = (y - cy) / b
    # sign(u) |u|^(n-1) written as u |u|^(n-2): exact for odd n too, and no sign() kernel.
    su = u * _abs_pow(u, n - 2)
    sv = v * _abs_pow(v, n - 2)
    h = su * u + sv * v
    return h, (n * su) / a, (n * sv) / b


class CPG(torch.nn.Module):
    """Six coupled super-elliptical oscillators, integrated for a batch of candidates.

    Args:
        omega: phase speed :math:`\\omega` (rad/s scale of the circulation).
        gamma: forcing :math:`\\gamma` towards the limit cycle.
        lam: coupling strength :math:`\\lambda`.
        n: shape exponent, an integer ``>= 2`` (2: ellipse, 4: rounded rectangle).
        cx, cy: centre :math:`(c_x, c_y)` of every oscillator (the nominal posture).
        min_axis: lower clamp of the semi-axes :math:`a, b` (:math:`H` is undefined at 0).

    The constants are plain Python attributes so that ``torch.jit.script(CPG(...))`` bakes
    them in; the module has no learnable parameters and its dtype follows ``params``.
    """

    def __init__(
        self,
        omega: float = 6.0,
        gamma: float = 3.0,
        lam: float = 0.2,
        n: int = 4,
        cx: float = 0.0,
        cy: float = 0.0,
        min_axis: float = 0.5,
    ) -> None:
        super().__init__()
        for name, value in (("omega", omega), ("gamma", gamma), ("lam", lam), ("cx", cx),
                            ("cy", cy), ("min_axis", min_axis)):
            if isinstance(value, bool) or not isinstance(value, Real) or not math.isfinite(value):
                raise ValueError(f"cpg.{name}={value!r}: expected a finite number")
        if isinstance(n, bool) or not isinstance(n, Integral) or n < 2:
            raise ValueError(f"cpg.n={n!r}: expected an integer >= 2 (powers are exact products)")
        if min_axis <= 0:
            raise ValueError(f"cpg.min_axis={min_axis!r}: expected > 0 (H is undefined at 0)")
        self.omega = float(omega)
        self.gamma = float(gamma)
        self.lam = float(lam)
        self.n = int(n)
        self.cx = float(cx)
        self.cy = float(cy)
        self.min_axis = float(min_axis)
        # Integers: TorchScript's torch.tensor(List[float]) rounds through float32.
        self.side_sign = [int(s) for s in SIDE_SIGN]
        self.stride_scale = STRIDE_SCALE
        self.lift_scale = LIFT_SCALE
        self.coxa_limits = JOINT_LIMITS["coxa"]
        self.femur_limits = JOINT_LIMITS["femur"]
        self.tibia_limits = JOINT_LIMITS["tibia"]
        self.state_box = STATE_BOX

    def extra_repr(self) -> str:
        return (f"omega={self.omega}, gamma={self.gamma}, lam={self.lam}, n={self.n}, "
                f"cx={self.cx}, cy={self.cy}, min_axis={self.min_axis}")

    def forward(
        self,
        params: Tensor,
        steps: int,
        dt: float,
        x0: Tensor | None = None,
        y0: Tensor | None = None,
    ) -> tuple[Tensor, Tensor]:
        """Same as :meth:`integrate`."""
        return self.integrate(params, steps, dt, x0, y0)

    @torch.jit.export
    def vector_field(
        self, x: Tensor, y: Tensor, a: Tensor, b: Tensor, coupling: Tensor
    ) -> tuple[Tensor, Tensor]:
        """Right-hand side of eqs. 1–2.

        Args:
            x, y: states, ``B x 6``.
            a, b: semi-axes, ``B x 6`` (already clamped to ``min_axis``).
            coupling: ``B x 6 x 6``, row ``i`` drives leg ``i``.

        Returns:
            ``(dx/dt, dy/dt)``, each ``B x 6``.
        """
        return self._vector_field(x, y, a, b, [coupling[:, :, j] for j in range(6)])

    def _vector_field(
        self, x: Tensor, y: Tensor, a: Tensor, b: Tensor, columns: list[Tensor]
    ) -> tuple[Tensor, Tensor]:
        # ``columns[j]`` is ``coupling[:, :, j]``, sliced once per integration, not per stage.
        h, h_x, h_y = superellipse(x, y, a, b, self.cx, self.cy, self.n)
        forcing = self.gamma * (1.0 - h)
        # An explicit loop in fixed order, not a matmul: its sums would round by batch layout.
        drive = torch.zeros_like(y)
        relative = y - self.cy
        for j in range(6):
            drive = drive + columns[j] * relative[:, j : j + 1]
        dx = forcing * h_x - self.omega * h_y
        dy = self.omega * h_x + forcing * h_y + self.lam * drive
        return dx, dy

    @torch.jit.export
    def integrate(
        self,
        params: Tensor,
        steps: int,
        dt: float,
        x0: Tensor | None = None,
        y0: Tensor | None = None,
    ) -> tuple[Tensor, Tensor]:
        """Integrate eqs. 1–3 with fixed-step RK4.

        Args:
            params: ``B x 48`` parameter vectors (see the module docstring); any values are
                accepted, :func:`validate_params` checks the paper's ranges.
            steps: number of RK4 steps (``>= 0``).
            dt: step, seconds (``> 0``), e.g. ``1/120`` at the control rate.
            x0, y0: optional ``B x 6`` initial states; by default each leg starts on its limit
                cycle at phase :math:`2\\pi i/6`. They are returned as given at index 0.

        Returns:
            ``(x, y)``, each ``B x (steps + 1) x 6``; index 0 is the initial state. Every later
            state is finite and inside the box :math:`c \\pm 1.5\\cdot\\text{axis}`.
        """
        if params.dim() != 2 or params.size(1) != 48:
            raise ValueError("params: expected shape B x 48")
        if steps < 0 or not dt > 0.0:
            raise ValueError("integrate: expected steps >= 0 and dt > 0")
        a, b, coupling = unpack_params(params)
        a = torch.clamp(a, min=self.min_axis)
        b = torch.clamp(b, min=self.min_axis)
        # From a fixed 6-vector, never from the batch: the same bits whatever B is.
        phase = torch.arange(6, dtype=torch.float64, device=a.device) * (math.pi / 3.0)
        cos, sin = torch.cos(phase), torch.sin(phase)
        radius = (_abs_pow(cos, self.n) + _abs_pow(sin, self.n)) ** (1.0 / self.n)
        if x0 is None:
            x = self.cx + a * (cos / radius).to(a.dtype)
        else:
            x = x0.to(dtype=a.dtype, device=a.device).expand_as(a)
        if y0 is None:
            y = self.cy + b * (sin / radius).to(b.dtype)
        else:
            y = y0.to(dtype=b.dtype, device=b.device).expand_as(b)
        x_lo, x_hi = self.cx - self.state_box * a, self.cx + self.state_box * a
        y_lo, y_hi = self.cy - self.state_box * b, self.cy + self.state_box * b
        half, sixth = 0.5 * dt, dt / 6.0
        columns = [coupling[:, :, j] for j in range(6)]
        xs, ys = [x], [y]
        for _ in range(steps):
            k1x, k1y = self._vector_field(x, y, a, b, columns)
            k2x, k2y = self._vector_field(x + half * k1x, y + half * k1y, a, b, columns)
            k3x, k3y = self._vector_field(x + half * k2x, y + half * k2y, a, b, columns)
            k4x, k4y = self._vector_field(x + dt * k3x, y + dt * k3y, a, b, columns)
            x = x + sixth * (k1x + 2.0 * k2x + 2.0 * k3x + k4x)
            y = y + sixth * (k1y + 2.0 * k2y + 2.0 * k3y + k4y)
            x = torch.nan_to_num(x, nan=self.cx, posinf=self.cx, neginf=self.cx)
            y = torch.nan_to_num(y, nan=self.cy, posinf=self.cy, neginf=self.cy)
            x = torch.minimum(torch.maximum(x, x_lo), x_hi)
            y = torch.minimum(torch.maximum(y, y_lo), y_hi)
            xs.append(x)
            ys.append(y)
        return torch.stack(xs, dim=1), torch.stack(ys, dim=1)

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
