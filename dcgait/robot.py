r"""The parametric hexapod: morphology, presets, damage and URDF rendering.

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

import math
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

XACRO_TEMPLATE = Path(__file__).resolve().parent / "urdf" / "hexapod.urdf.xacro"
URDF_DIR = XACRO_TEMPLATE.parent


def joint_names() -> list[str]:
    """The 18 revolute joints in URDF order: ``leg0_coxa, leg0_femur, leg0_tibia, leg1_coxa, …``."""
    return [f"leg{i}_{link}" for i in range(6) for link in LINKS]


#: What a fault breaks: a joint's motor, a link's length, or the whole leg.
FAULT_KINDS: tuple[str, ...] = ("locked", "torque", "passive", "short", "missing")
_SPEC_FORMS = ("<leg>.<joint>:locked:<rad>, <leg>.<joint>:torque:<fraction>, "
               "<leg>.<joint>:passive, <leg>.<link>:short:<factor> or <leg>:missing")


@dataclass(frozen=True)
class JointFault:
    """A fault of one joint, one link or one whole leg, as field tests of damage recovery
    inflict them.

    Args:
        leg: ``LF, LM, LB, RF, RM, RB`` (or its index 0..5).
        joint: ``coxa``, ``femur`` or ``tibia`` (the joint, or for ``short`` the link of
            that name); ``None`` for ``missing``.
        locked: radians, within the joint's limits: the joint is seized at this angle
            (absolute, in the leg frame — not relative to the nominal posture).
        torque: fraction in ``(0, 1)`` of :data:`JOINT_EFFORT` the motor still gives.
        passive: the joint has no motor: it swings freely under zero motor torque.
        short: the link is this fraction in ``(0, 1)`` of its length (broken off); the
            controller keeps the intact robot's posture, as a robot that does not know.
        missing: the leg is gone below the coxa: its femur, tibia and foot are removed
            from the URDF, so they have no mass, inertia or contact by construction (a
            massless stand-in lifted clear would need each switched off, and keep joints the
            CPG drives); the coxa stump stays, with no motor.

    Exactly one of ``locked`` / ``torque`` / ``passive`` / ``short`` / ``missing``
    describes the fault (:attr:`kind`).

    >>> JointFault("LM", "femur", locked=0.3).to_dict()
    {'leg': 'LM', 'joint': 'femur', 'locked': 0.3}
    >>> JointFault.parse("LM:missing").to_dict()
    {'leg': 'LM', 'missing': True}
    """

    leg: str
    joint: str | None = None
    locked: float | None = None
    torque: float | None = None
    passive: bool = False
    short: float | None = None
    missing: bool = False

    def __post_init__(self) -> None:
        leg = LEG_NAMES[self.leg] if isinstance(self.leg, int) and 0 <= self.leg < 6 \
            else self.leg
        if leg not in LEG_NAMES:
            raise ValueError(f"damage.leg={self.leg!r}: use one of {list(LEG_NAMES)} (or 0..5)")
        object.__setattr__(self, "leg", leg)
        for flag in ("passive", "missing"):
            if not isinstance(getattr(self, flag), bool):
                raise ValueError(f"damage {leg}: {flag}={getattr(self, flag)!r} must be "
                                 f"true or false")
        given = [self.locked is not None, self.torque is not None, self.passive,
                 self.short is not None, self.missing]
        if self.missing:
            if self.joint is not None or sum(given) > 1:
                raise ValueError(f"damage {leg}.{self.joint}: missing=True is a fault of the "
                                 f"whole leg; write {leg}:missing alone (no joint)")
            return
        where = f"damage {leg}.{self.joint}"
        if self.joint not in LINKS:
            raise ValueError(f"damage.joint={self.joint!r} of leg {leg}: use one of "
                             f"{list(LINKS)}")
        if sum(given) != 1:
            raise ValueError(f"{where}: give either locked=<angle rad> or torque=<fraction>, "
                             f"or one of passive=True, short=<factor in (0, 1)>")
        if self.locked is not None:
            lo, hi = JOINT_LIMITS[self.joint]
            if not _is_real(self.locked) or not lo <= self.locked <= hi:
                raise ValueError(f"{where}: locked={self.locked!r} is not an angle in the "
                                 f"joint's limits [{lo}, {hi}] rad")
            object.__setattr__(self, "locked", float(self.locked))
        elif self.torque is not None:
            if not _is_real(self.torque) or not 0.0 < self.torque < 1.0:
                raise ValueError(f"{where}: torque={self.torque!r} is not a fraction in (0, 1) "
                                 f"of the {JOINT_EFFORT} N m effort")
            object.__setattr__(self, "torque", float(self.torque))
        elif self.short is not None:
            if not _is_real(self.short) or not 0.0 < self.short < 1.0:
                raise ValueError(f"{where}: short={self.short!r} is not a fraction in (0, 1) "
                                 f"of the link's length")
            object.__setattr__(self, "short", float(self.short))

    @property
    def kind(self) -> str:
        """Which of :data:`FAULT_KINDS` this fault is."""
        return next(k for k in FAULT_KINDS
                    if getattr(self, k) is not None and getattr(self, k) is not False)

    @property
    def index(self) -> tuple[int, int]:
        """(leg, joint) indices into ``6 x 3`` tables (not for a ``missing`` leg)."""
        return LEG_NAMES.index(self.leg), LINKS.index(self.joint)

    def to_dict(self) -> dict:
        if self.missing:
            return {"leg": self.leg, "missing": True}
        return {"leg": self.leg, "joint": self.joint, self.kind: getattr(self, self.kind)}

    def __str__(self) -> str:
        """The :meth:`parse` form."""
        if self.missing:
            return f"{self.leg}:missing"
        if self.passive:
            return f"{self.leg}.{self.joint}:passive"
        return f"{self.leg}.{self.joint}:{self.kind}:{getattr(self, self.kind)!r}"

    @classmethod
    def parse(cls, text: str) -> JointFault:
        """From one of ``"<leg>.<joint>:locked:<rad>"``, ``"<leg>.<joint>:torque:<fraction>"``,
        ``"<leg>.<joint>:passive"``, ``"<leg>.<link>:short:<factor>"`` or ``"<leg>:missing"``,
        e.g. ``"LM.femur:locked:0.3"`` (the command-line form of ``infer.py damage=...``)."""
        parts = str(text).split(":")
        where = parts[0].split(".")
        kind = parts[1] if len(parts) > 1 else None
        valued = kind in ("locked", "torque", "short")
        shape = {"missing": (1, 2), "passive": (2, 2)}.get(kind, (2, 3) if valued else None)
        if shape is None or (len(where), len(parts)) != shape:
            raise ValueError(f"damage={text!r}: write {_SPEC_FORMS}, e.g. LM.femur:locked:0.3")
        if kind == "missing":
            return cls(where[0], missing=True)
        if kind == "passive":
            return cls(where[0], where[1], passive=True)
        try:
            value = float(parts[2])
        except ValueError:
            raise ValueError(f"damage={text!r}: {parts[2]!r} is not a number") from None
        return cls(where[0], where[1], **{kind: value})

    @classmethod
    def coerce(cls, value) -> JointFault:
        """A JointFault from itself, its :meth:`to_dict` form or its :meth:`parse` string."""
        if isinstance(value, JointFault):
            return value
        if isinstance(value, str):
            return cls.parse(value)
        if isinstance(value, dict) and "leg" in value and set(value) <= {
                "leg", "joint", *FAULT_KINDS}:
            return cls(**value)
        raise ValueError(f"damage: {value!r} is not a fault; give {{leg, joint, locked}} "
                         f"(or torque, passive, short), {{leg, missing: true}} or a string "
                         f"like 'LM.femur:locked:0.3'")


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
        faults: failed joints, links and legs (:class:`JointFault`, or their dict / string
            forms), at most one per joint's motor and one per link; a missing leg has no
            other fault; empty for an intact robot.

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
        # a link's length and its joint's motor fail independently; a missing leg has neither
        slots = [(f.leg, "leg") if f.missing else (f.leg, f.joint, f.kind == "short")
                 for f in faults]
        for f, slot in zip(faults, slots):
            if slots.count(slot) > 1:
                what = f"leg {f.leg}" if f.missing else f"joint {f.leg}.{f.joint}"
                raise ValueError(f"robot.faults: {what} has more than one fault")
            if not f.missing and (f.leg, "leg") in slots:
                raise ValueError(f"robot.faults: leg {f.leg} is missing; drop its fault "
                                 f"{f}")
            if f.short is not None:
                length = getattr(self, f.joint)[LEG_NAMES.index(f.leg)] * f.short
                if length < MIN_LENGTH:
                    raise ValueError(f"damage {f}: leaves {length:.4g} m of the {f.joint}, "
                                     f"below {MIN_LENGTH} m; use a larger factor")
        order = {leg: i for i, leg in enumerate(LEG_NAMES)}
        object.__setattr__(self, "faults", tuple(sorted(faults, key=lambda f: (
            order[f.leg], -1 if f.missing else LINKS.index(f.joint), FAULT_KINDS.index(f.kind)))))

    def identity(self) -> tuple:
        """What makes two robots the same robot: lengths and faults, not the name."""
        return self.coxa, self.femur, self.tibia, self.faults

    @property
    def intact(self) -> Morphology:
        """The same robot with every joint working (same name)."""
        return Morphology(self.name, self.coxa, self.femur, self.tibia)

    def with_faults(self, faults, name: str | None = None) -> Morphology:
        """This robot with ``faults`` (replacing any it had), named ``name``."""
        return Morphology(name or self.name, self.coxa, self.femur, self.tibia, tuple(faults))

    @property
    def missing_legs(self) -> tuple[bool, ...]:
        """Per leg (LF, LM, LB, RF, RM, RB): whether it is missing."""
        gone = {f.leg for f in self.faults if f.missing}
        return tuple(leg in gone for leg in LEG_NAMES)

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

        The fraction is 1 for an intact joint, the fault's for a weak one and 0 for a locked,
        a passive one and every joint of a missing leg; a locked joint's angle (radians) is
        the second column, 0 elsewhere. (Two columns, the exported artifact's input, cannot
        tell a passive joint from one locked at 0 rad.) A shortened link does not change it.
        """
        table = torch.zeros(6, 3, 2, dtype=dtype)
        table[..., 0] = 1.0
        for f in self.faults:
            if f.missing:
                table[LEG_NAMES.index(f.leg)] = 0.0
            elif f.short is None:
                table[f.index] = torch.tensor([f.torque or 0.0, f.locked or 0.0], dtype=dtype)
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
        """Link lengths as designed, ``6 x 3`` (legs x coxa/femur/tibia), metres: what the
        controller's posture is computed from, faults or not."""
        return torch.tensor([self.coxa, self.femur, self.tibia], dtype=dtype).T.contiguous()

    def built_lengths(self, dtype: torch.dtype = torch.float64) -> torch.Tensor:
        """Link lengths as the damaged robot has them, ``6 x 3``, metres: a shortened link
        scaled by its factor, a missing leg's femur and tibia 0 (its coxa stump stays)."""
        lengths = self.lengths(dtype)
        for f in self.faults:
            if f.missing:
                lengths[LEG_NAMES.index(f.leg), 1:] = 0.0
            elif f.short is not None:
                lengths[f.index] *= f.short
        return lengths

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


def nearest_preset(robot: Morphology, among) -> str:
    """The name among ``among`` (names of :data:`PRESETS`) of the preset whose link lengths
    are nearest to ``robot``'s (Euclidean, over the 18 lengths as designed)."""
    lengths = robot.lengths()
    return min(among, key=lambda p: float((PRESETS[p].lengths() - lengths).norm()))


#: The damage sets of :func:`damage_set`, ``<name>.yaml`` each.
DAMAGE_SET_DIR = XACRO_TEMPLATE.parent.parent / "conf" / "damage_set"


def damage_set(source: str | Path | dict = "field") -> list[tuple[str, Morphology]]:
    """The damaged robots of a damage set (``conf/damage_set/<name>.yaml``).

    A set is ``{robots: [<preset>, ...], conditions: [{name, faults: [...]}, ...]}``; every
    condition is inflicted on every robot (faults as :class:`JointFault` accepts them).

    Args:
        source: a set's name in :data:`DAMAGE_SET_DIR`, a YAML file, or the mapping itself.

    Returns:
        ``(name, robot)`` per robot and condition, robots outermost, in file order; the name
        is ``<preset>_<condition>`` and is the robot's; ``robot.intact`` is the preset's
        lengths, the pre-damage robot.

    Raises:
        ValueError: one line naming the set and the bad entry.
    """
    import yaml

    label = "damage_set"
    if not isinstance(source, dict):
        path = Path(source)
        if path.suffix not in (".yaml", ".yml"):
            label, path = f"damage_set={source}", DAMAGE_SET_DIR / f"{source}.yaml"
            if not path.exists():
                known = sorted(p.stem for p in DAMAGE_SET_DIR.glob("*.yaml"))
                raise ValueError(f"{label}: no such set; choose one of {known}")
        else:
            label = f"damage_set={path}"
        source = yaml.safe_load(path.read_text())
    if not isinstance(source, dict) or set(source) != {"robots", "conditions"}:
        raise ValueError(f"{label}: expected the keys robots and conditions")
    robots, conditions = source["robots"], source["conditions"]
    if not isinstance(robots, list) or not robots or not all(r in PRESETS for r in robots):
        raise ValueError(f"{label}: robots={robots!r} must list presets of {sorted(PRESETS)}")
    if not isinstance(conditions, list) or not conditions:
        raise ValueError(f"{label}: conditions must be a non-empty list")
    out: list[tuple[str, Morphology]] = []
    for robot in robots:
        for i, condition in enumerate(conditions):
            where = f"{label}: conditions[{i}]"
            if not isinstance(condition, dict) or set(condition) != {"name", "faults"}:
                raise ValueError(f"{where}: expected {{name, faults: [...]}}, got {condition!r}")
            where = f"{where} ({condition['name']})"
            if not isinstance(condition["faults"], list) or not condition["faults"]:
                raise ValueError(f"{where}: faults must be a non-empty list")
            name = f"{robot}_{condition['name']}"
            try:
                out.append((name, PRESETS[robot].with_faults(condition["faults"], name)))
            except ValueError as e:
                raise ValueError(f"{where}: {e}") from None
    names = [name for name, _ in out]
    for name in names:
        if names.count(name) > 1:
            raise ValueError(f"{label}: condition {name!r} appears more than once")
    return out


def render_urdf(morphology: Morphology) -> str:
    """The URDF of ``morphology``, rendered from :data:`XACRO_TEMPLATE` with xacro.

    Deterministic: the same morphology always gives the same bytes.
    """
    import xacro

    mappings = {"name": morphology.name}
    built = morphology.built_lengths()
    for i in range(6):
        mappings[f"present{i}"] = "false" if morphology.missing_legs[i] else "true"
        for j, link in enumerate(LINKS):
            mappings[f"{link}{i}"] = repr(float(built[i, j]))
    for key, value in _template_constants().items():
        mappings[key] = repr(value)
    limits = morphology.joint_limits()
    # a locked joint is seized, not driven: it keeps the full effort as a brake
    effort = JOINT_EFFORT * morphology.actuation()[..., 0]
    for f in morphology.faults:
        if f.locked is not None:
            effort[f.index] = JOINT_EFFORT
    for i in range(6):
        for j, link in enumerate(LINKS):
            mappings[f"{link}_lower{i}"] = repr(float(limits[i, j, 0]))
            mappings[f"{link}_upper{i}"] = repr(float(limits[i, j, 1]))
            mappings[f"{link}_effort{i}"] = repr(float(effort[i, j]))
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
