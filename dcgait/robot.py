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
import tempfile
import types
from dataclasses import dataclass, field
from pathlib import Path

import torch

LEG_NAMES: tuple[str, ...] = ("LF", "LM", "LB", "RF", "RM", "RB")
LINKS: tuple[str, ...] = ("coxa", "femur", "tibia")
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
class Morphology:
    """A hexapod's kinematic model: a name and per-leg link lengths (metres).

    Args:
        name: identifier, used for file names (letters, digits, ``_`` and ``-``).
        coxa: 6 coxa lengths, legs LF, LM, LB, RF, RM, RB (the paper's :math:`L_{x1}`).
        femur: 6 femur lengths (:math:`L_{x2}`).
        tibia: 6 tibia lengths (:math:`L_{x3}`).

    Raises:
        ValueError: naming the link and the leg, when a length is missing, not finite or
            outside ``[0.005, 0.5]`` m.

    >>> Morphology.preset("normal").lengths().shape
    torch.Size([6, 3])
    """

    name: str
    coxa: tuple[float, ...] = field(default=())
    femur: tuple[float, ...] = field(default=())
    tibia: tuple[float, ...] = field(default=())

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
        return {"name": self.name, "coxa": list(self.coxa), "femur": list(self.femur),
                "tibia": list(self.tibia)}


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
        "effort": JOINT_EFFORT, "velocity": JOINT_VELOCITY,
    }
    for link, (lo, hi) in JOINT_LIMITS.items():
        consts[f"{link}_lower"], consts[f"{link}_upper"] = lo, hi
    for i, (x, y, yaw) in enumerate(HIP_MOUNTS):
        consts[f"mount_x{i}"], consts[f"mount_y{i}"], consts[f"mount_yaw{i}"] = x, y, yaw
    return consts


def write_urdf(morphology: Morphology, directory: Path | str = URDF_DIR) -> Path:
    """Write ``<directory>/<name>.urdf`` atomically and return its path."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    text = render_urdf(morphology)
    path = directory / f"{morphology.name}.urdf"
    with tempfile.NamedTemporaryFile("w", dir=directory, suffix=".tmp", delete=False) as f:
        f.write(text)
    Path(f.name).replace(path)
    return path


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
    coxa, femur, tibia = lengths[..., 0], lengths[..., 1], lengths[..., 2]
    splay = nominal_posture(lengths)[..., 2]
    reach = coxa + femur + tibia
    depth = tibia * torch.cos(splay)
    extent = 2.0 * (coxa + femur + tibia * torch.sin(splay)) * sin_half_sweep
    return torch.stack([coxa, femur, tibia, reach, depth, extent], dim=-1)
