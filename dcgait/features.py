r"""Discretization and the four feature groups of the factor graph.

Each factor of the graph (eqs. 7–8) scores one correspondence :math:`\phi_i` between a CPG
parameter :math:`p_i` at one of its 21 discrete levels and the context — behavior
:math:`\mathcal{B}`, environment :math:`\mathcal{E}` and model :math:`\mathcal{M}`. As in DCG
(h2sl), its features are the Cartesian product of four groups of boolean features,

.. math::

    f_{(j, v, p, c)}(\phi, p_i, l, x) = [\phi = j]\ g_v(\mathrm{kind}(p_i), l)\
        [p_i = p]\ h_c(x),

- correspondence :math:`j \in \{\text{false}, \text{true}\}` (2),
- CPG-parameter-value features :math:`g_v` of the parameter's kind and level (:math:`V`),
- CPG-parameter features :math:`[p_i = p]`, one per parameter (:math:`P = 48`),
- model-and-environment features :math:`h_c` of the context (:math:`C`),

so the weight space has :math:`2 \cdot V \cdot P \cdot C` entries — 2 x 180 x 48 x 132 =
2,280,960 for the paper's features (``conf/features/paper.yaml``). The factor graph never
forms these product vectors; it keeps the groups apart (:mod:`dcgait.factor_graph`).

The labelled correspondences of a library are :class:`dcgait.training.LabelledSet`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import torch
from torch import Tensor

from ._checks import is_int
from .cpg import NUM_PARAMS, PARAM_RANGES, param_kinds, param_names
from .kinematics import LEG_FEATURE_NAMES, analytic_leg_features
from .library import BEHAVIORS, MAX_OBSTACLE_HEIGHT, Example
from .robot import LEG_NAMES, LINKS, MAX_LENGTH, MIN_LENGTH, NUM_JOINTS, NUM_LEGS, Morphology

KINDS: tuple[str, ...] = tuple(PARAM_RANGES)
GROUPS: tuple[str, ...] = ("correspondence", "value", "parameter", "context")
#: Value-feature tests on a level ``l`` against the feature's level ``t``.
VALUE_TESTS: dict[str, str] = {
    "equal": "level == {t}",
    "at_least": "level >= {t}",
    "near": "|level - {t}| <= 1",
}
#: Damage-feature tests on each joint's :meth:`~dcgait.robot.Morphology.actuation`.
DAMAGE_TESTS: dict[str, str] = {
    "torque": "torque fraction <= {t} (a locked joint's is 0)",
    "locked_angle": "locked, at an angle >= {t} rad",
}
#: Context thresholds are ``x >= t - THRESHOLD_TOLERANCE`` (metres) so that a height or
#: length written as 0.01, computed as 0.1 * 0.1 or passed in float32 meets ``t = 0.01``.
THRESHOLD_TOLERANCE = 1e-6


class Discretization(torch.nn.Module):
    """Uniform levels of each CPG parameter across its range (:data:`dcgait.cpg.PARAM_RANGES`).

    Args:
        levels: levels per parameter, ``torch.linspace(lo, hi, levels)`` of its kind's range.
        dtype: dtype of :attr:`values`.

    Attributes:
        values: ``48 x levels`` buffer, the value of every level of every parameter.

    >>> Discretization().values[0, [0, 10, 20]].tolist()  # a0 ranges over [0, 4.5]
    [0.0, 2.25, 4.5]
    """

    def __init__(self, levels: int = 21, dtype: torch.dtype = torch.float64) -> None:
        super().__init__()
        if not is_int(levels) or levels < 2:
            raise ValueError(f"discretization: levels={levels!r} must be an integer >= 2")
        self.levels = levels
        per_kind = torch.stack(
            [torch.linspace(lo, hi, levels, dtype=torch.float64) for lo, hi in
             PARAM_RANGES.values()]
        )
        self.register_buffer("values", per_kind[param_kinds()].to(dtype))

    def extra_repr(self) -> str:
        return f"levels={self.levels}"

    def to_levels(self, params: Tensor) -> Tensor:
        """The nearest level of each parameter (ties go to the lower level).

        Args:
            params: ``... x 48`` parameter values; values outside the range map to the end
                levels.

        Returns:
            ``... x 48`` long tensor of levels in ``[0, levels)``.
        """
        params = torch.as_tensor(params)
        if params.shape[-1:] != (NUM_PARAMS,):
            raise ValueError(f"params: expected shape ... x 48, got {tuple(params.shape)}")
        if not bool(torch.isfinite(params).all()):
            raise ValueError("params: not all finite, so they have no nearest level")
        distance = (params.to(self.values.dtype).unsqueeze(-1) - self.values).abs()
        return distance.argmin(dim=-1)

    def snap(self, params: Tensor) -> Tensor:
        """``params`` (``... x 48``) moved to their nearest levels' values, dtype of
        :attr:`values`: what any model on this grid can propose for that gait."""
        return self.to_values(self.to_levels(params))

    def to_values(self, levels: Tensor) -> Tensor:
        """The value of each parameter's level.

        Args:
            levels: ``... x 48`` integer levels in ``[0, levels)``.

        Returns:
            ``... x 48`` values, dtype of :attr:`values`.
        """
        levels = torch.as_tensor(levels)
        if levels.shape[-1:] != (NUM_PARAMS,) or levels.is_floating_point():
            raise ValueError(f"levels: expected an integer tensor ... x 48, got "
                             f"{levels.dtype} {tuple(levels.shape)}")
        if bool((levels < 0).any()) or bool((levels >= self.levels).any()):
            raise ValueError(f"levels: expected values in [0, {self.levels - 1}]")
        table = self.values.expand(*levels.shape, self.levels)
        return table.gather(-1, levels.unsqueeze(-1)).squeeze(-1)

    def to_dict(self) -> dict:
        return {"levels": self.levels,
                "ranges": {kind: list(bounds) for kind, bounds in PARAM_RANGES.items()}}

    @classmethod
    def from_dict(cls, doc: Mapping) -> Discretization:
        """Inverse of :meth:`to_dict`; the ranges must be this code's :data:`PARAM_RANGES`."""
        if not isinstance(doc, Mapping) or set(doc) != {"levels", "ranges"}:
            raise ValueError(f"discretization: expected keys levels, ranges, got {doc!r}")
        ranges = {k: tuple(v) for k, v in dict(doc["ranges"]).items()}
        if ranges != PARAM_RANGES:
            raise ValueError(f"discretization: ranges {ranges} differ from this code's "
                             f"PARAM_RANGES {PARAM_RANGES}")
        return cls(doc["levels"])


@dataclass(frozen=True)
class Feature:
    """One boolean feature of a group: a short name and what it tests."""

    name: str
    description: str


@dataclass(frozen=True)
class ThresholdFamily:
    """The context features that test one quantity against its thresholds: as the quantity
    grows (a torque fraction: as it falls) they come true in ``features``' order, so those
    that hold are a prefix of it (:meth:`FeatureSpec.threshold_families`).

    Attributes:
        quantity: a leg-feature column (``coxa``, ``femur``, ``tibia``, ``reach``,
            ``extent``; ``depth``: the shortest tibia's, one family over every leg),
            ``obstacle_height``, or a damage test (``torque``, ``locked_angle``).
        part: the leg (leg columns but depth) or the joint (damage tests) it tests; -1 for
            the whole robot.
        thresholds: in the order their tests come true.
        features: the context-feature indices in that order, one tuple per copy of the tests
            (depth: one per leg, each leg's depth being the same quantity).
    """

    quantity: str
    part: int
    thresholds: tuple[float, ...]
    features: tuple[tuple[int, ...], ...]


class FeatureSpec:
    """The four feature groups whose Cartesian product is the factor graph's weight space.

    Build it from a config mapping (``conf/features/*.yaml``)::

        levels: 21
        value:                        # per kind (a, b, k), on the parameter's level
          equal: [0, 1, ..., 20]      # "level == t"
          at_least: [1, ..., 20]      # "level >= t"
          near: [1, ..., 19]          # "|level - t| <= 1"
        context:
          behaviors: [walk]           # one-hot; with one behavior it is the bias
          obstacle_height: [0.005, ...]   # "obstacle_height >= t" (metres)
          leg:                        # per leg, on dcgait.kinematics.analytic_leg_features
            coxa: [0.0625, ...]       # "<leg> coxa >= t" (metres)
            ...
          damage:                     # optional; per joint, on Morphology.actuation()
            torque: [0.0, 0.1, ...]   # "<leg>.<joint> torque fraction <= t" (locked: 0)
            locked_angle: [0.0, ...]  # "<leg>.<joint> is locked at an angle >= t" (rad)

    A value feature of kind ``a`` is false for parameters of kind ``b`` and ``k``. Context
    features are ordered behaviors, obstacle heights, then leg by leg (LF, LM, LB, RF, RM, RB)
    that leg's thresholds on coxa, femur, tibia, reach, depth and extent, then (with
    ``damage``) joint by joint (LF coxa, LF femur, …, RB tibia) its torque thresholds and its
    locked-angle thresholds. Without ``damage`` the spec cannot tell a damaged robot from
    the intact one (the paper's features).

    Args:
        config: the mapping above (a ``DictConfig`` converted with ``OmegaConf.to_container``
            or a plain dict).

    Raises:
        ValueError: one line naming the first bad key or value.
    """

    def __init__(self, config: Mapping) -> None:
        self._config = _parse_config(config)
        self.levels: int = self._config["levels"]
        self.behaviors: tuple[str, ...] = tuple(self._config["context"]["behaviors"])
        self.obstacle_heights: tuple[float, ...] = tuple(
            self._config["context"]["obstacle_height"])
        self.leg_thresholds: dict[str, tuple[float, ...]] = {
            column: tuple(t) for column, t in self._config["context"]["leg"].items()}
        damage = self._config["context"].get("damage", {})
        self.damage_thresholds: dict[str, tuple[float, ...]] = {
            test: tuple(damage.get(test, ())) for test in DAMAGE_TESTS}
        self._value_tests = [(kind, test, t) for kind in KINDS
                             for test in VALUE_TESTS for t in self._config["value"][test]]
        self._encoder = self.encoder()
        self.features: dict[str, tuple[Feature, ...]] = {
            "correspondence": (Feature("phi=false", "the correspondence is false"),
                               Feature("phi=true", "the correspondence is true")),
            "value": tuple(self._value_feature(*v) for v in self._value_tests),
            "parameter": tuple(
                Feature(f"param={name}", f"this is parameter {name} (leg {LEG_NAMES[i // 8]})")
                for i, name in enumerate(param_names())),
            "context": self._context_features(),
        }

    @classmethod
    def from_dict(cls, config: Mapping) -> FeatureSpec:
        return cls(config)

    def to_dict(self) -> dict:
        """The canonical config; ``FeatureSpec.from_dict(spec.to_dict()) == spec``."""
        context = {"behaviors": list(self.behaviors),
                   "obstacle_height": list(self.obstacle_heights),
                   "leg": {c: list(t) for c, t in self.leg_thresholds.items()}}
        if "damage" in self._config["context"]:
            context["damage"] = {t: list(v) for t, v in self.damage_thresholds.items()}
        return {"levels": self.levels,
                "value": {test: list(ts) for test, ts in self._config["value"].items()},
                "context": context}

    def __eq__(self, other: object) -> bool:
        return isinstance(other, FeatureSpec) and self.to_dict() == other.to_dict()

    def __hash__(self) -> int:
        return hash(repr(self.to_dict()))

    def __repr__(self) -> str:
        two, v, p, c = self.counts
        return f"FeatureSpec({two} x {v} x {p} x {c} = {self.num_weights:,} weights)"

    @property
    def counts(self) -> tuple[int, int, int, int]:
        """Sizes of the groups (correspondence, value, parameter, context)."""
        return tuple(len(self.features[g]) for g in GROUPS)

    @property
    def num_weights(self) -> int:
        return math.prod(self.counts)

    def describe(self) -> str:
        """Every feature of every group, one per line: ``group[index] name: description``."""
        lines = [repr(self)]
        for group in GROUPS:
            lines.append(f"{group} ({len(self.features[group])}):")
            lines += [f"  {group}[{i}] {f.name}: {f.description}"
                      for i, f in enumerate(self.features[group])]
        return "\n".join(lines)

    def value_features(self, dtype: torch.dtype = torch.float64) -> Tensor:
        """Which value features hold for each parameter at each level.

        Returns:
            ``48 x levels x V`` table of 0/1: entry ``[p, l, v]`` is :math:`g_v(kind(p), l)`.
        """
        kinds = torch.tensor(param_kinds())
        level = torch.arange(self.levels)
        table = torch.zeros(NUM_PARAMS, self.levels, len(self._value_tests), dtype=torch.bool)
        for v, (kind, test, t) in enumerate(self._value_tests):
            holds = {"equal": level == t, "at_least": level >= t,
                     "near": (level - t).abs() <= 1}[test]
            table[:, :, v] = (kinds == KINDS.index(kind)).unsqueeze(1) & holds
        return table.to(dtype)

    def value_feature_kinds(self) -> list[str]:
        """The kind (``a``, ``b`` or ``k``) of each of the ``V`` value features."""
        return [kind for kind, _, _ in self._value_tests]

    def context_groups(self) -> dict[str, list[int]]:
        """Indices of the context features by group: ``behavior``, ``obstacle_height``,
        ``leg_<column>`` for each leg-feature column (all legs together) and
        ``damage_<test>`` for each damage test the spec has (all joints together)."""
        nb, nh = len(self.behaviors), len(self.obstacle_heights)
        groups = {"behavior": list(range(nb)), "obstacle_height": list(range(nb, nb + nh))}
        per_leg = sum(len(t) for t in self.leg_thresholds.values())
        offset = nb + nh
        for column, thresholds in self.leg_thresholds.items():
            groups[f"leg_{column}"] = [offset + leg * per_leg + j for leg in range(NUM_LEGS)
                                       for j in range(len(thresholds))]
            offset += len(thresholds)
        offset = nb + nh + NUM_LEGS * per_leg
        per_joint = sum(len(t) for t in self.damage_thresholds.values())
        for test, thresholds in self.damage_thresholds.items():
            if thresholds:
                groups[f"damage_{test}"] = [offset + joint * per_joint + j for joint in
                                            range(NUM_JOINTS) for j in range(len(thresholds))]
            offset += len(thresholds)
        return groups

    def threshold_families(self) -> list[ThresholdFamily]:
        """Every context feature but the behavior's by the quantity it tests, for a scorer
        that bins each quantity once instead of testing each threshold: the leg columns'
        families (per column in spec order, leg by leg), the obstacle height's, then per
        damage test its families joint by joint. A quantity without thresholds has none."""
        groups = self.context_groups()

        def family(quantity: str, part: int, thresholds, indices: list[list[int]],
                   falling: bool = False) -> ThresholdFamily:
            order = sorted(range(len(thresholds)), key=lambda i: thresholds[i], reverse=falling)
            return ThresholdFamily(quantity, part, tuple(thresholds[i] for i in order),
                                   tuple(tuple(copy[i] for i in order) for copy in indices))

        def per(copies: int, indices: list[int], size: int) -> list[list[int]]:
            return [indices[c * size:(c + 1) * size] for c in range(copies)]

        families = []
        for column, tests in self.leg_thresholds.items():
            legs = per(NUM_LEGS, groups.get(f"leg_{column}", []), len(tests))
            if tests and column == "depth":
                families.append(family(column, -1, tests, legs))
            elif tests:
                families += [family(column, leg, tests, [legs[leg]]) for leg in range(NUM_LEGS)]
        if self.obstacle_heights:
            families.append(family("obstacle_height", -1, self.obstacle_heights,
                                   [groups["obstacle_height"]]))
        for test, tests in self.damage_thresholds.items():
            joints = per(NUM_JOINTS, groups.get(f"damage_{test}", []), len(tests))
            families += [family(test, joint, tests, [joints[joint]], falling=test == "torque")
                         for joint in range(NUM_JOINTS if tests else 0)]
        return families

    def encoder(self) -> ContextEncoder:
        """A fresh :class:`ContextEncoder` (TorchScript-able) computing this spec's ``C``
        context features."""
        columns = [LEG_FEATURE_NAMES.index(c) for c, ts in self.leg_thresholds.items()
                   for _ in ts]
        thresholds = [t for ts in self.leg_thresholds.values() for t in ts]
        return ContextEncoder(len(self.behaviors),
                              torch.tensor(self.obstacle_heights, dtype=torch.float64),
                              torch.tensor(columns, dtype=torch.long),
                              torch.tensor(thresholds, dtype=torch.float64),
                              torch.tensor(self.damage_thresholds["torque"],
                                           dtype=torch.float64),
                              torch.tensor(self.damage_thresholds["locked_angle"],
                                           dtype=torch.float64))

    def context_features(self, morphology: Morphology | Tensor, obstacle_height: float,
                         behavior: str, dtype: torch.dtype = torch.float64) -> Tensor:
        """Validate one context and encode it.

        Args:
            morphology: a :class:`~dcgait.robot.Morphology` (its faults are the damage
                features) or its ``6 x 3`` leg lengths (coxa, femur, tibia per leg; metres;
                an intact robot).
            obstacle_height: metres, in ``[0, MAX_OBSTACLE_HEIGHT]``.
            behavior: one of :attr:`behaviors`.
            dtype: of the result.

        Returns:
            ``C`` tensor of 0/1.

        Raises:
            ValueError: one line naming the field outside the spec's domain, e.g.
                ``context: obstacle_height=-0.01 is outside [0, 0.1] m``.
        """
        lengths = _validate_lengths(morphology)
        actuation = (morphology.actuation() if isinstance(morphology, Morphology)
                     else Morphology.from_lengths("query", lengths).actuation())
        height = validate_height(obstacle_height)
        if behavior not in self.behaviors:
            raise ValueError(f"context: behavior={behavior!r} is not one of "
                             f"{list(self.behaviors)}")
        x = self._encoder(lengths.unsqueeze(0), torch.tensor([height], dtype=torch.float64),
                          torch.tensor([self.behaviors.index(behavior)]),
                          actuation.unsqueeze(0))
        return x[0].to(dtype)

    def example_context(self, example: Example, dtype: torch.dtype = torch.float64) -> Tensor:
        """:meth:`context_features` of a library example; ``C``."""
        return self.context_features(example.morphology, example.obstacle_height,
                                     example.behavior, dtype)

    def _value_feature(self, kind: str, test: str, t: int) -> Feature:
        lo, hi = PARAM_RANGES[kind]
        step = (hi - lo) / (self.levels - 1)
        meaning = {"equal": f"value {lo + t * step:.4g}",
                   "at_least": f"value >= {lo + t * step:.4g}",
                   "near": f"value within one step ({step:.4g}) of {lo + t * step:.4g}"}[test]
        return Feature(f"{kind}: {VALUE_TESTS[test].format(t=t)}",
                       f"a parameter of kind {kind} at {meaning}; false for other kinds")

    def _context_features(self) -> tuple[Feature, ...]:
        features = [Feature(f"behavior={b}", f"the behavior is {b!r}") for b in self.behaviors]
        features += [Feature(f"obstacle_height>={t:g}",
                             f"the terrain's obstacle height is at least {t:g} m")
                     for t in self.obstacle_heights]
        for leg in LEG_NAMES:
            for column, thresholds in self.leg_thresholds.items():
                features += [Feature(f"{leg}.{column}>={t:g}",
                                     f"leg {leg}'s {column} (analytic_leg_features) is at "
                                     f"least {t:g} m") for t in thresholds]
        for leg in LEG_NAMES:
            for link in LINKS:
                features += [Feature(f"{leg}.{link}.torque<={t:g}",
                                     f"joint {leg}.{link} gives at most {t:g} of its torque "
                                     f"(0 when locked)")
                             for t in self.damage_thresholds["torque"]]
                features += [Feature(f"{leg}.{link}.locked>={t:g}",
                                     f"joint {leg}.{link} is locked at an angle >= {t:g} rad")
                             for t in self.damage_thresholds["locked_angle"]]
        return tuple(features)


class ContextEncoder(torch.nn.Module):
    r"""The model-and-environment features :math:`h_c` of a batch of contexts.

    Made by :meth:`FeatureSpec.encoder`; no validation here (that is
    :meth:`FeatureSpec.context_features`), so it scripts and runs on the robot.
    Thresholds hold at ``x >= t - 1e-6`` (:data:`THRESHOLD_TOLERANCE`).

    Args:
        num_behaviors: size of the behavior one-hot.
        height_thresholds: ``H`` obstacle-height thresholds (metres).
        leg_columns: ``T`` columns of :func:`~dcgait.kinematics.analytic_leg_features`.
        leg_thresholds: ``T`` thresholds on those columns (metres), applied to every leg.
        torque_thresholds: ``Q`` thresholds on each joint's torque fraction (may be empty).
        locked_thresholds: ``A`` thresholds on each locked joint's angle, rad (may be empty).
    """

    def __init__(self, num_behaviors: int, height_thresholds: Tensor, leg_columns: Tensor,
                 leg_thresholds: Tensor, torque_thresholds: Tensor | None = None,
                 locked_thresholds: Tensor | None = None) -> None:
        super().__init__()
        self.tolerance = THRESHOLD_TOLERANCE
        none = torch.zeros(0, dtype=leg_thresholds.dtype)
        self.register_buffer("behavior_index", torch.arange(num_behaviors))
        self.register_buffer("height_thresholds", height_thresholds)
        self.register_buffer("leg_columns", leg_columns)
        self.register_buffer("leg_thresholds", leg_thresholds)
        self.register_buffer("torque_thresholds",
                             none if torque_thresholds is None else torque_thresholds)
        self.register_buffer("locked_thresholds",
                             none if locked_thresholds is None else locked_thresholds)

    def forward(self, lengths: Tensor, obstacle_height: Tensor, behavior: Tensor,
                actuation: Tensor | None = None) -> Tensor:
        """Encode contexts.

        Args:
            lengths: ``B x 6 x 3`` leg lengths (coxa, femur, tibia), metres.
            obstacle_height: ``B`` metres.
            behavior: ``B`` long, index into the spec's behaviors.
            actuation: ``B x 6 x 3 x 2`` (torque fraction, locked angle) per joint
                (:meth:`~dcgait.robot.Morphology.actuation`); ``None`` for intact robots.

        Returns:
            ``B x C`` of 0/1, dtype of ``lengths``: behavior one-hot, height thresholds, each
            leg's thresholds, then each joint's damage thresholds.
        """
        dtype = self.leg_thresholds.dtype
        legs = analytic_leg_features(lengths.to(dtype))
        leg = legs[:, :, self.leg_columns] >= self.leg_thresholds - self.tolerance
        height = (obstacle_height.to(dtype).unsqueeze(1)
                  >= self.height_thresholds - self.tolerance)
        onehot = behavior.unsqueeze(1) == self.behavior_index
        if self.torque_thresholds.numel() + self.locked_thresholds.numel() == 0:
            # the paper's features do not see damage: no work for it on the query path
            return torch.cat([onehot, height, leg.flatten(1)], dim=1).to(lengths.dtype)
        if actuation is None:
            torque = torch.ones(lengths.shape[0], 18, 1, dtype=dtype)
            angle = torch.zeros(lengths.shape[0], 18, 1, dtype=dtype)
        else:
            joints = actuation.to(dtype).reshape(-1, 18, 2)
            torque, angle = joints[:, :, 0:1], joints[:, :, 1:2]
        weak = torque <= self.torque_thresholds + self.tolerance
        locked = (torque <= self.tolerance) & (angle >= self.locked_thresholds - self.tolerance)
        damage = torch.cat([weak, locked], dim=2)
        return torch.cat([onehot, height, leg.flatten(1), damage.flatten(1)],
                         dim=1).to(lengths.dtype)


def _validate_lengths(morphology: Morphology | Tensor) -> Tensor:
    if isinstance(morphology, Morphology):
        return morphology.lengths()
    lengths = torch.as_tensor(morphology, dtype=torch.float64)
    if lengths.shape != (6, 3):
        raise ValueError(f"context: lengths have shape {tuple(lengths.shape)}, expected 6 x 3 "
                         f"(legs {', '.join(LEG_NAMES)} x {', '.join(LINKS)})")
    bad = ~(torch.isfinite(lengths) & (lengths >= MIN_LENGTH) & (lengths <= MAX_LENGTH))
    if bool(bad.any()):
        leg, link = (int(i) for i in bad.nonzero()[0])
        raise ValueError(f"context: lengths[{leg}, {link}] ({LEG_NAMES[leg]} {LINKS[link]})="
                         f"{float(lengths[leg, link]):.6g} is outside [{MIN_LENGTH}, "
                         f"{MAX_LENGTH}] m")
    return lengths


def validate_height(obstacle_height: float, max_height: float = MAX_OBSTACLE_HEIGHT) -> float:
    """``obstacle_height`` as a float, or a one-line ``ValueError`` outside ``[0, max_height]``."""
    try:
        height = float(obstacle_height)
    except (TypeError, ValueError, RuntimeError):
        raise ValueError(f"context: obstacle_height={obstacle_height!r} is not a number "
                         f"(metres)") from None
    if not (math.isfinite(height) and 0.0 <= height <= max_height):
        raise ValueError(f"context: obstacle_height={height!r} is outside [0, {max_height}] m")
    return height


def _parse_config(config: Mapping) -> dict:
    """Check a features config and return it with plain types (see :class:`FeatureSpec`)."""
    if not isinstance(config, Mapping):
        raise ValueError(f"features: expected a mapping, got {type(config).__name__}")
    _check_keys("features", config, {"levels", "value", "context"})
    levels = config["levels"]
    if not is_int(levels) or levels < 2:
        raise ValueError(f"features.levels: {levels!r} must be an integer >= 2")
    value = config["value"]
    if not isinstance(value, Mapping):
        raise ValueError("features.value: expected a mapping of tests to level lists")
    unknown = set(value) - set(VALUE_TESTS)
    if unknown:
        raise ValueError(f"features.value: unknown test(s) {sorted(unknown)}; "
                         f"use {list(VALUE_TESTS)}")
    parsed_value = {}
    for test in VALUE_TESTS:
        ts = list(value.get(test, []))
        for t in ts:
            if not is_int(t) or not 0 <= t < levels:
                raise ValueError(f"features.value.{test}: {t!r} is not a level in "
                                 f"[0, {levels - 1}]")
        if len(set(ts)) != len(ts):
            raise ValueError(f"features.value.{test}: repeated levels {ts}")
        parsed_value[test] = ts
    if not any(parsed_value.values()):
        raise ValueError("features.value: no value features")
    context = config["context"]
    if not isinstance(context, Mapping):
        raise ValueError("features.context: expected a mapping")
    required = {"behaviors", "obstacle_height", "leg"}
    if not required <= set(context) <= required | {"damage"}:
        raise ValueError(f"features.context: expected keys {sorted(required)} (and "
                         f"optionally damage), got {sorted(context)}")
    behaviors = list(context["behaviors"])
    if not behaviors or any(b not in BEHAVIORS for b in behaviors) or \
            len(set(behaviors)) != len(behaviors):
        raise ValueError(f"features.context.behaviors: {behaviors!r} must be distinct names "
                         f"from {list(BEHAVIORS)}")
    heights = _thresholds("features.context.obstacle_height", context["obstacle_height"])
    leg = context["leg"]
    if not isinstance(leg, Mapping) or set(leg) - set(LEG_FEATURE_NAMES):
        raise ValueError(f"features.context.leg: expected a mapping with keys from "
                         f"{list(LEG_FEATURE_NAMES)}, got {leg!r}")
    parsed_context = {"behaviors": behaviors, "obstacle_height": heights,
                      "leg": {c: _thresholds(f"features.context.leg.{c}", leg[c])
                              for c in LEG_FEATURE_NAMES if c in leg}}
    if "damage" in context:
        damage = context["damage"]
        if not isinstance(damage, Mapping) or set(damage) - set(DAMAGE_TESTS):
            raise ValueError(f"features.context.damage: expected a mapping with keys from "
                             f"{list(DAMAGE_TESTS)}, got {damage!r}")
        parsed_context["damage"] = {t: _thresholds(f"features.context.damage.{t}",
                                                   damage.get(t, [])) for t in DAMAGE_TESTS}
    return {"levels": levels, "value": parsed_value, "context": parsed_context}


def _check_keys(where: str, mapping: Mapping, keys: set[str]) -> None:
    if set(mapping) != keys:
        raise ValueError(f"{where}: expected keys {sorted(keys)}, got {sorted(mapping)}")


def _thresholds(where: str, values) -> list[float]:
    out = []
    for t in values:
        if isinstance(t, bool) or not isinstance(t, (int, float)) or not math.isfinite(t):
            raise ValueError(f"{where}: {t!r} is not a finite number (metres)")
        out.append(float(t))
    return out
