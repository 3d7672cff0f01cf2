r"""The parametric hexapod: morphology, presets, URDF rendering and kinematic features.

A hexapod leg is a serial chain of three revolute joints — coxa (yaw about the body's
vertical), femur (pitch) and tibia (pitch) — whose link lengths are the paper's
:math:`L_{x1}, L_{x2}, L_{x3}` (Sec. IV). Legs are indexed 0..5 as LF, LM, LB, RF, RM, RB and
forward is world +Y.

Each leg has its own frame at the coxa joint: :math:`x` points away from the body, :math:`z`
up. At the zero configuration the coxa and femur links lie along :math:`x` and the tibia
hangs straight down, so the foot tip sits at :math:`(L_1 + L_2, 0, -L_3)`. The femur and
tibia rotate about :math:`-y`, which makes a positive femur angle lift the foot and a positive
tibia angle swing the foot outward, on every leg. A positive coxa angle swings a right foot
forward and a left foot backward; :data:`SIDE_SIGN` undoes that.

The *nominal posture* is the zero configuration. Because the coxa axis is vertical, the foot
stays at the nominal depth whatever the coxa angle, which is what the CPG mapping relies on
to keep stance feet on the ground line.
"""

from __future__ import annotations

import contextlib
import functools
import io
import math
import types
from dataclasses import dataclass, field
from pathlib import Path

import torch

from ._io import atomic_write_text

LEG_NAMES: tuple[str, ...] = ("LF", "LM", "LB", "RF", "RM", "RB")
LINKS: tuple[str, ...] = ("coxa", "femur", "tibia")
#: Legs, and actuated joints (coxa, femur, tibia of each leg, in URDF order).
NUM_LEGS, NUM_JOINTS = len(LEG_NAMES), len(LEG_NAMES) * len(LINKS)
#: +1 where a positive coxa angle moves the foot forward (right legs), -1 on the left.
SIDE_SIGN: tuple[float, ...] = (-1.0, -1.0, -1.0, 1.0, 1.0, 1.0)

#: Lengths a Morphology accepts, metres.
MIN_LENGTH, MAX_LENGTH = 0.005, 0.5

#: Joint limits, radians, the same on every leg (lower, upper).
JOINT_LIMITS: dict[str, tuple[float, float]] = {
    "coxa": (-0.8, 0.8),
    "femur": (-1.2, 1.2),
    "tibia": (-1.6, 1.6),
}
_SIN_HALF_COXA_SWEEP = math.sin((JOINT_LIMITS["coxa"][1] - JOINT_LIMITS["coxa"][0]) / 2)
JOINT_EFFORT = 3.0  # N m, each joint
JOINT_VELOCITY = 8.0  # rad/s, each joint

# Body box and leg mounts. Front and back hips sit ahead of / behind the body centre and
# their legs splay 30 degrees outward (the paper's Fig. 1), which widens the support polygon.
BODY_SIZE = (0.14, 0.26, 0.04)  # x (width), y (length), z (height), metres
BODY_DENSITY = 600.0  # kg/m^3
LEG_DENSITY = 1200.0  # kg/m^3
LEG_RADIUS = 0.01  # link cylinders, metres
FOOT_RADIUS = 0.012  # sphere foot, metres
FOOT_FRICTION = 1.0
HIP_MOUNTS: tuple[tuple[float, float, float], ...] = (
    # x, y, yaw of each leg frame in the body frame
    (-0.07, 0.11, math.radians(150.0)),
    (-0.07, 0.0, math.radians(180.0)),
    (-0.07, -0.11, math.radians(210.0)),
    (0.07, 0.11, math.radians(30.0)),
    (0.07, 0.0, math.radians(0.0)),
    (0.07, -0.11, math.radians(-30.0)),
)

XACRO_TEMPLATE = Path(__file__).resolve().parent.parent / "urdf" / "hexapod.urdf.xacro"
URDF_DIR = XACRO_TEMPLATE.parent

#: Columns of :func:`leg_features` (per leg).
LEG_FEATURE_NAMES: tuple[str, ...] = ("coxa", "femur", "tibia", "reach", "depth", "extent")


def joint_names() -> list[str]:
    """The 18 revolute joints in URDF order: ``leg0_coxa, leg0_femur, leg0_tibia, leg1_coxa, …``."""
    return [f"leg{i}_{link}" for i in range(6) for link in LINKS]


@dataclass(frozen=True)
class JointFault:
    """A failed actuator of one joint: locked at an angle, or torque-limited.

    Args:
        leg: ``LF, LM, LB, RF, RM, RB`` (or its index 0..5).
        joint: ``coxa``, ``femur`` or ``tibia``.
        locked: radians, within the joint's limits: the joint is seized at this angle
            (absolute, in the leg frame — not relative to the nominal posture).
        torque: fraction in ``(0, 1)`` of :data:`JOINT_EFFORT` the motor still gives.

    Exactly one of ``locked`` / ``torque`` describes the fault.

    >>> JointFault("LM", "femur", locked=0.3).to_dict()
    {'leg': 'LM', 'joint': 'femur', 'locked': 0.3}
    """

    leg: str
    joint: str
    locked: float | None = None
    torque: float | None = None

    def __post_init__(self) -> None:
        leg = LEG_NAMES[self.leg] if isinstance(self.leg, int) and 0 <= self.leg < 6 \
            else self.leg
        if leg not in LEG_NAMES:
            raise ValueError(f"damage.leg={self.leg!r}: use one of {list(LEG_NAMES)} (or 0..5)")
        object.__setattr__(self, "leg", leg)
        where = f"damage {leg}.{self.joint}"
        if self.joint not in LINKS:
            raise ValueError(f"damage.joint={self.joint!r} of leg {leg}: use one of "
                             f"{list(LINKS)}")
        if (self.locked is None) == (self.torque is None):
            raise ValueError(f"{where}: give either locked=<angle rad> or torque=<fraction>")
        if self.locked is not None:
            lo, hi = JOINT_LIMITS[self.joint]
            if not _is_real(self.locked) or not lo <= self.locked <= hi:
                raise ValueError(f"{where}: locked={self.locked!r} is not an angle in the "
                                 f"joint's limits [{lo}, {hi}] rad")
            object.__setattr__(self, "locked", float(self.locked))
        else:
            if not _is_real(self.torque) or not 0.0 < self.torque < 1.0:
                raise ValueError(f"{where}: torque={self.torque!r} is not a fraction in (0, 1) "
                                 f"of the {JOINT_EFFORT} N m effort")
            object.__setattr__(self, "torque", float(self.torque))

    @property
    def index(self) -> tuple[int, int]:
        """(leg, joint) indices into ``6 x 3`` tables."""
        return LEG_NAMES.index(self.leg), LINKS.index(self.joint)

    def to_dict(self) -> dict:
        value = {"locked": self.locked} if self.locked is not None else {"torque": self.torque}
        return {"leg": self.leg, "joint": self.joint, **value}

    @classmethod
    def parse(cls, text: str) -> JointFault:
        """From ``"<leg>.<joint>:locked:<rad>"`` or ``"<leg>.<joint>:torque:<fraction>"``,
        e.g. ``"LM.femur:locked:0.3"`` (the command-line form of ``infer.py damage=...``)."""
        parts = str(text).split(":")
        joint = parts[0].split(".") if parts else []
        if len(parts) != 3 or len(joint) != 2 or parts[1] not in ("locked", "torque"):
            raise ValueError(f"damage={text!r}: write <leg>.<joint>:locked:<rad> or "
                             f"<leg>.<joint>:torque:<fraction>, e.g. LM.femur:locked:0.3")
        try:
            value = float(parts[2])
        except ValueError:
            raise ValueError(f"damage={text!r}: {parts[2]!r} is not a number") from None
        return cls(joint[0], joint[1], **{parts[1]: value})

    @classmethod
    def coerce(cls, value) -> JointFault:
        """A JointFault from itself, its :meth:`to_dict` form or its :meth:`parse` string."""
        if isinstance(value, JointFault):
            return value
        if isinstance(value, str):
            return cls.parse(value)
        if isinstance(value, dict) and {"leg", "joint"} <= set(value) <= {
                "leg", "joint", "locked", "torque"}:
            return cls(**value)
        raise ValueError(f"damage: {value!r} is not a fault; give {{leg, joint, locked}} or "
                         f"{{leg, joint, torque}} or 'LM.femur:locked:0.3'")


def _is_real(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


@dataclass(frozen=True)
class Morphology:
    """A hexapod's kinematic model: a name, per-leg link lengths (metres) and failed joints.

    Args:
        name: identifier, used for file names (letters, digits, ``_`` and ``-``).
        coxa: 6 coxa lengths, legs LF, LM, LB, RF, RM, RB (the paper's :math:`L_{x1}`).
        femur: 6 femur lengths (:math:`L_{x2}`).
        tibia: 6 tibia lengths (:math:`L_{x3}`).
        faults: failed joints (:class:`JointFault`, or their dict / string forms), at most
            one per joint; empty for an intact robot.

    Raises:
        ValueError: naming the link and the leg, when a length is missing, not finite or
            outside ``[0.005, 0.5]`` m; naming the joint of a malformed fault.

    >>> Morphology.preset("normal").lengths().shape
    torch.Size([6, 3])
    """

    name: str
    coxa: tuple[float, ...] = field(default=())
    femur: tuple[float, ...] = field(default=())
    tibia: tuple[float, ...] = field(default=())
    faults: tuple[JointFault, ...] = field(default=())

    def __post_init__(self) -> None:
        if not self.name or not all(c.isalnum() or c in "_-" for c in self.name):
            raise ValueError(
                f"robot.name={self.name!r}: use letters, digits, '_' or '-' (it names files)"
            )
        for link in LINKS:
            values = getattr(self, link)
            try:
                values = tuple(float(v) for v in values)
            except (TypeError, ValueError):
                raise ValueError(
                    f"robot.{link}: expected 6 numbers (metres), got {values!r}"
                ) from None
            if len(values) != 6:
                raise ValueError(
                    f"robot.{link}: expected 6 lengths (legs {', '.join(LEG_NAMES)}), "
                    f"got {len(values)}"
                )
            for leg, v in zip(LEG_NAMES, values):
                if not math.isfinite(v) or not MIN_LENGTH <= v <= MAX_LENGTH:
                    raise ValueError(
                        f"robot.{link} of leg {leg}: {v!r} m is not a length in "
                        f"[{MIN_LENGTH}, {MAX_LENGTH}] m"
                    )
            object.__setattr__(self, link, values)
        if isinstance(self.faults, (str, dict, JointFault)):
            raise ValueError("robot.faults: expected a list of faults, got a single one")
        faults = tuple(JointFault.coerce(f) for f in self.faults)
        joints = [f.index for f in faults]
        for f in faults:
            if joints.count(f.index) > 1:
                raise ValueError(f"robot.faults: joint {f.leg}.{f.joint} has more than one fault")
        object.__setattr__(self, "faults", tuple(sorted(faults, key=lambda f: f.index)))

    @property
    def intact(self) -> Morphology:
        """The same robot with every joint working (same name)."""
        return Morphology(self.name, self.coxa, self.femur, self.tibia)

    def with_faults(self, faults, name: str | None = None) -> Morphology:
        """This robot with ``faults`` (replacing any it had), named ``name``."""
        return Morphology(name or self.name, self.coxa, self.femur, self.tibia, tuple(faults))

    def joint_limits(self) -> torch.Tensor:
        """``6 x 3 x 2`` (lower, upper) per joint, radians; a locked joint's are its angle."""
        limits = torch.tensor([JOINT_LIMITS[link] for link in LINKS],
                              dtype=torch.float64).expand(6, 3, 2).clone()
        for f in self.faults:
            if f.locked is not None:
                limits[f.index] = f.locked
        return limits

    def actuation(self, dtype: torch.dtype = torch.float64) -> torch.Tensor:
        """What each joint's motor can do, ``6 x 3 x 2``: (torque fraction, locked angle).

        The fraction is 1 for an intact joint, the fault's for a weak one and 0 for a locked
        one, whose angle (radians) is the second column; the second column is 0 elsewhere.
        """
        table = torch.zeros(6, 3, 2, dtype=dtype)
        table[..., 0] = 1.0
        for f in self.faults:
            table[f.index] = torch.tensor([0.0, f.locked] if f.locked is not None
                                          else [f.torque, 0.0], dtype=dtype)
        return table

    @classmethod
    def preset(cls, name: str) -> Morphology:
        """One of :data:`PRESETS` by name."""
        if name not in PRESETS:
            raise ValueError(f"robot={name!r} is not a preset; choose one of {sorted(PRESETS)}")
        return PRESETS[name]

    @classmethod
    def from_lengths(cls, name: str, lengths: torch.Tensor) -> Morphology:
        """From a ``6 x 3`` tensor of (coxa, femur, tibia) per leg."""
        rows = torch.as_tensor(lengths, dtype=torch.float64)
        if rows.shape != (6, 3):
            raise ValueError(f"leg lengths: expected shape 6 x 3, got {tuple(rows.shape)}")
        return cls(name, *(tuple(rows[:, j].tolist()) for j in range(3)))

    def lengths(self, dtype: torch.dtype = torch.float64) -> torch.Tensor:
        """Link lengths, ``6 x 3`` (legs x coxa/femur/tibia), metres."""
        return torch.tensor([self.coxa, self.femur, self.tibia], dtype=dtype).T.contiguous()

    def to_dict(self) -> dict:
        """Plain form; ``faults`` appears only for a damaged robot."""
        doc = {"name": self.name, "coxa": list(self.coxa), "femur": list(self.femur),
               "tibia": list(self.tibia)}
        if self.faults:
            doc["faults"] = [f.to_dict() for f in self.faults]
        return doc


def _symmetric(name: str, coxa: float, femur: float, tibia: float) -> Morphology:
    return Morphology(name, (coxa,) * 6, (femur,) * 6, (tibia,) * 6)


_NORMAL = (0.05, 0.0191, 0.1206)
_TALL = (0.1, 0.03, 0.24)
_MIDDLE = (False, True, False, False, True, False)
_LEFT = (True, True, True, False, False, False)


def _mixed(name: str, which: tuple[bool, ...], base: tuple, other: tuple) -> Morphology:
    pick = [other if w else base for w in which]
    return Morphology(name, *(tuple(p[j] for p in pick) for j in range(3)))


#: The paper's kinematic models (Sec. IV, Fig. 2).
PRESETS: dict[str, Morphology] = {
    "normal": _symmetric("normal", *_NORMAL),
    "tall": _symmetric("tall", *_TALL),
    "tall_short_middle": _mixed("tall_short_middle", _MIDDLE, _TALL, _NORMAL),
    "normal_long_middle": _mixed("normal_long_middle", _MIDDLE, _NORMAL, _TALL),
    "asymmetric": _mixed("asymmetric", _LEFT, _TALL, _NORMAL),
}


def render_urdf(morphology: Morphology) -> str:
    """The URDF of ``morphology``, rendered from :data:`XACRO_TEMPLATE` with xacro.

    Deterministic: the same morphology always gives the same bytes.
    """
    import xacro

    mappings = {"name": morphology.name}
    for i in range(6):
        for link in LINKS:
            mappings[f"{link}{i}"] = repr(getattr(morphology, link)[i])
    for key, value in _template_constants().items():
        mappings[key] = repr(value)
    limits, actuation = morphology.joint_limits(), morphology.actuation()
    for i in range(6):
        for j, link in enumerate(LINKS):
            mappings[f"{link}_lower{i}"] = repr(float(limits[i, j, 0]))
            mappings[f"{link}_upper{i}"] = repr(float(limits[i, j, 1]))
            # a locked joint is seized, not driven: it keeps the full effort as a brake
            fraction = float(actuation[i, j, 0]) or 1.0
            mappings[f"{link}_effort{i}"] = repr(JOINT_EFFORT * fraction)
    doc = xacro.process_file(str(XACRO_TEMPLATE), mappings=mappings)
    # xacro's banner names the template's absolute path, which would make the bytes depend on
    # where the repository was cloned; replace it with a location-free provenance line.
    while doc.firstChild.nodeType == doc.COMMENT_NODE:
        doc.removeChild(doc.firstChild)
    note = (f" generated by dcgait.robot.render_urdf from urdf/{XACRO_TEMPLATE.name} for "
            f"morphology {morphology.to_dict()} ")
    doc.insertBefore(doc.createComment(note), doc.firstChild)
    return doc.toprettyxml(indent="  ")


def _template_constants() -> dict[str, float]:
    consts = {
        "body_x": BODY_SIZE[0], "body_y": BODY_SIZE[1], "body_z": BODY_SIZE[2],
        "body_density": BODY_DENSITY, "leg_density": LEG_DENSITY,
        "leg_radius": LEG_RADIUS, "foot_radius": FOOT_RADIUS, "foot_friction": FOOT_FRICTION,
        "velocity": JOINT_VELOCITY,
    }
    for i, (x, y, yaw) in enumerate(HIP_MOUNTS):
        consts[f"mount_x{i}"], consts[f"mount_y{i}"], consts[f"mount_yaw{i}"] = x, y, yaw
    return consts


def write_urdf(morphology: Morphology, directory: Path | str = URDF_DIR) -> Path:
    """Write ``<directory>/<name>.urdf`` atomically and return its path."""
    return atomic_write_text(Path(directory) / f"{morphology.name}.urdf", render_urdf(morphology))


def foot_chains(urdf: str, dtype: torch.dtype = torch.float64) -> list:
    """Six pytorch-kinematics serial chains ``base -> leg{i}_foot`` from a URDF string."""
    import pytorch_kinematics as pk
    import pytorch_kinematics.transforms as tf
    import pytorch_kinematics.urdf as pk_urdf

    # pytorch-kinematics 0.10.0 parses every rpy in float32 and builds the Chain in float32,
    # which puts ~1e-8 m errors on the yawed leg mounts; build in the requested dtype instead.
    def convert_transform(origin):
        if origin is None:
            return tf.Transform3d(dtype=dtype)
        rpy = torch.tensor(origin.rpy, dtype=dtype)
        return tf.Transform3d(rot=tf.quaternion_from_euler(rpy, "sxyz"), pos=origin.xyz,
                              dtype=dtype)

    patched = {"_convert_transform": convert_transform,
               "chain": types.SimpleNamespace(Chain=functools.partial(pk.chain.Chain, dtype=dtype))}
    saved = {name: getattr(pk_urdf, name) for name in patched}
    try:
        for name, value in patched.items():
            setattr(pk_urdf, name, value)
        # urdf_parser_py warns on stderr about PyBullet's <contact> tag, which is valid for us.
        with contextlib.redirect_stderr(io.StringIO()):
            chain = pk.build_chain_from_urdf(urdf.encode() if isinstance(urdf, str) else urdf)
    finally:
        for name, value in saved.items():
            setattr(pk_urdf, name, value)
    return [pk.SerialChain(chain, f"leg{i}_foot", "base", dtype=dtype) for i in range(6)]


def nominal_posture(lengths: torch.Tensor) -> torch.Tensor:
    """Joint angles of the nominal posture, ``... x 6 x 3`` (coxa, femur, tibia) from lengths.

    Coxa and femur are 0. A leg longer than the shortest one splays its tibia outward until
    its foot reaches the same depth, :math:`\\psi_i = \\arccos(\\min_j L_{j3} / L_{i3})`, so
    that every foot touches the ground with the body level (the asymmetric presets would
    otherwise stand on their long legs, rolled by ~40 degrees). Symmetric robots stand at
    the zero configuration. TorchScript-able.
    """
    tibia = lengths[..., 2]
    depth = tibia.min(dim=-1, keepdim=True).values
    splay = torch.acos(torch.clamp(depth / tibia, max=1.0))
    zeros = torch.zeros_like(splay)
    return torch.stack([zeros, zeros, splay], dim=-1)


def leg_features(morphology: Morphology, dtype: torch.dtype = torch.float64) -> torch.Tensor:
    """Kinematic features of each leg, by forward kinematics of the rendered URDF.

    Columns (:data:`LEG_FEATURE_NAMES`), metres:

    - ``coxa, femur, tibia``: distances between consecutive joint origins and the foot tip at
      the zero configuration (the link lengths, recovered from the URDF);
    - ``reach``: coxa joint to foot tip with the tibia swung out in line with the femur
      (femur 0, tibia :math:`\\pi/2`), the leg's maximum reach;
    - ``depth``: height of the coxa joint above the foot tip in the nominal posture
      (:func:`nominal_posture`);
    - ``extent``: horizontal distance between the foot positions at the coxa's lower and upper
      limits in the nominal posture — the longest stride the leg can sweep.

    Returns:
        ``6 x 6`` tensor (legs x features), equal to :func:`analytic_leg_features` of the
        morphology's lengths to ~1e-12 in float64.
    """
    chains = foot_chains(render_urdf(morphology), dtype=dtype)
    lo, hi = JOINT_LIMITS["coxa"]
    nominal = nominal_posture(morphology.lengths(dtype))
    rows = []
    for i, chain in enumerate(chains):
        splay = float(nominal[i, 2])
        q = torch.tensor([[0.0, 0.0, 0.0], [0.0, 0.0, math.pi / 2], [0.0, 0.0, splay],
                          [lo, 0.0, splay], [hi, 0.0, splay]], dtype=dtype)
        frames = chain.forward_kinematics(q, end_only=False)
        origins = [frames[f"leg{i}_{link}_link"].get_matrix()[:, :3, 3] for link in LINKS]
        foot = frames[f"leg{i}_foot"].get_matrix()[:, :3, 3]
        zero = [o[0] for o in origins] + [foot[0]]
        lengths = [torch.linalg.norm(zero[k + 1] - zero[k]) for k in range(3)]
        reach = torch.linalg.norm(foot[1] - origins[0][1])
        depth = origins[0][2, 2] - foot[2, 2]
        extent = torch.linalg.norm((foot[4] - foot[3])[:2])
        rows.append(torch.stack([*lengths, reach, depth, extent]))
    return torch.stack(rows)


def analytic_leg_features(lengths: torch.Tensor,
                          sin_half_sweep: float = _SIN_HALF_COXA_SWEEP) -> torch.Tensor:
    """Closed form of :func:`leg_features` for leg lengths ``... x 6 x 3``; TorchScript-able.

    ``sin_half_sweep`` is :math:`\\sin` of half the coxa's range (an argument only because
    TorchScript cannot read module-level floats).

    Returns:
        ``... x 6 x 6`` (coxa, femur, tibia, reach, depth, extent per leg).
    """
    # The splay of nominal_posture, computed inline and kept ``... x 6 x 1``: one query's
    # encoder is dominated by per-operation dispatch, so fewer, wider operations.
    coxa, femur, tibia = (lengths.narrow(-1, i, 1) for i in range(3))
    splay = torch.acos(torch.clamp(tibia.amin(dim=-2, keepdim=True) / tibia, max=1.0))
    reach = coxa + femur + tibia
    depth = tibia * torch.cos(splay)
    extent = 2.0 * (coxa + femur + tibia * torch.sin(splay)) * sin_half_sweep
    return torch.cat([lengths, reach, depth, extent], dim=-1)


#: How :func:`sample_morphology` lets the six legs share lengths.
SYMMETRIES: tuple[str, ...] = ("symmetric", "pairs", "sides", "free")
#: Legs sharing lengths under each symmetry, as a group index per leg (LF, LM, LB, RF, RM, RB).
_SYMMETRY_GROUPS: dict[str, tuple[int, ...]] = {
    "symmetric": (0, 0, 0, 0, 0, 0),
    "pairs": (0, 1, 2, 0, 1, 2),  # left/right mirror images, front/middle/back differ
    "sides": (0, 0, 0, 1, 1, 1),  # one set of lengths per side, like the asymmetric preset
    "free": (0, 1, 2, 3, 4, 5),
}


def sample_morphology(name: str, generator: torch.Generator,
                      ranges: dict[str, tuple[float, float]], symmetry: str = "free",
                      ) -> Morphology:
    """A robot whose link lengths are uniform in ``ranges`` (per link, metres).

    Args:
        name: the robot's name.
        generator: the source of every draw (3 per group of legs sharing lengths).
        ranges: ``{"coxa": (lo, hi), "femur": ..., "tibia": ...}``.
        symmetry: one of :data:`SYMMETRIES`.
    """
    if symmetry not in _SYMMETRY_GROUPS:
        raise ValueError(f"symmetry={symmetry!r}: choose one of {list(SYMMETRIES)}")
    if set(ranges) != set(LINKS):
        raise ValueError(f"ranges: expected keys {list(LINKS)}, got {sorted(ranges)}")
    groups = _SYMMETRY_GROUPS[symmetry]
    u = torch.rand(max(groups) + 1, 3, generator=generator, dtype=torch.float64)
    lo = torch.tensor([ranges[link][0] for link in LINKS], dtype=torch.float64)
    hi = torch.tensor([ranges[link][1] for link in LINKS], dtype=torch.float64)
    # round to 0.1 mm: the URDF and the library file then carry short, exact numbers
    lengths = torch.round((lo + u * (hi - lo))[list(groups)] * 1e4) / 1e4
    return Morphology.from_lengths(name, lengths)
