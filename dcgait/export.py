r"""Artifacts for the robot: the whole query as one TorchScript module, and a torch.export program.

The online query (Fig. 3, blue box) maps a context — morphology :math:`\mathcal{M}` (leg
lengths), environment :math:`\mathcal{E}` (obstacle height) and behavior :math:`\mathcal{B}` —
to the ``width`` most likely parameter sets of eq. 7,

.. math::

    h = h(\mathcal{B}, \mathcal{E}, \mathcal{M}) \in \{0, 1\}^C, \qquad
    \log p(\phi_p = \text{true} \mid p, l, h) = -\operatorname{softplus}(-(G h)_{p, l}),

    \text{beams} = \operatorname{top}_k \Big\{ \textstyle\sum_p
        \log p(\phi_p = \text{true} \mid p, l_p, h) \Big\}_{l \in \{0..L-1\}^{48}},

composed of :class:`~dcgait.features.ContextEncoder` (:math:`h`),
:class:`~dcgait.factor_graph.Scorer` (the folded table :math:`G`, ``48 x L x C``) and
:class:`~dcgait.search.BeamSearch` (exact top-k), with each beam's levels mapped to parameter
values by the :class:`~dcgait.features.Discretization`; the robot's module computes
:math:`G h` as :class:`LookupScorer`, one precomputed row per threshold family. Everything
after the fold is fixed-shape tensor code, so :class:`RobotInference` scripts, and the robot
needs torch but not dcgait.

The artifacts compute in float64: the folded table is ``48 x 21 x 132`` (1 MB) and its cost is
a ``1008 x 132`` matrix-vector product, so float32 would save nothing worth the rounding of a
48-term log-likelihood sum (~1e-5) and the reordering of near-tied beams it would cause.

``robot_inference.pt`` (TorchScript, deprecated since torch 2.9 but the format the robot runs)
and ``cpg.pt`` (the scripted :class:`~dcgait.cpg.CPG`, to turn a beam into joint targets) are
written by :func:`export_torchscript`; ``scoring_program.pt2`` (``torch.export``, the forward
path) by :func:`export_program`. Each carries its documentation, feature spec, discretization
and provenance as extra files.
"""

from __future__ import annotations

import copy
import datetime
import json
import math
import os
import warnings
from collections.abc import Mapping
from pathlib import Path

import torch
import torch.nn.functional as F
from torch import Tensor

from ._checks import is_int
from ._io import atomic_write
from .cpg import CPG, NUM_PARAMS, param_names
from .factor_graph import CheckpointError, FactorGraph, Scorer, load_checkpoint
from .features import (
    DAMAGE_TESTS,
    THRESHOLD_TOLERANCE,
    ContextEncoder,
    Discretization,
    FeatureSpec,
    validate_height,
)
from .provenance import file_sha256
from .robot import (
    _SIN_HALF_COXA_SWEEP,
    JOINT_LIMITS,
    JOINT_VELOCITY,
    LEG_NAMES,
    LINKS,
    MAX_LENGTH,
    MIN_LENGTH,
    NUM_JOINTS,
    NUM_LEGS,
    Morphology,
    joint_names,
)
from .search import BeamSearch
from .sim import MAX_OBSTACLE_HEIGHT

__all__ = [
    "ContextScorer",
    "LookupScorer",
    "RobotInference",
    "export_program",
    "export_torchscript",
    "query_beams",
]

ARTIFACT_FORMAT = "dcgait.robot_inference"
ARTIFACT_VERSION = 1
#: Messages of torch >= 2.9's TorchScript deprecation warnings (script, save, load).
_TORCHSCRIPT_DEPRECATED = r"`torch\.jit\.\w+` is deprecated"


class ContextScorer(torch.nn.Module):
    r"""Context to :math:`\log p(\phi = \text{true} \mid p, l, x)`: encoder and folded scorer.

    The scoring half of :class:`RobotInference`, and what :func:`export_program` exports.

    Args:
        encoder: the feature spec's :class:`~dcgait.features.ContextEncoder`.
        scorer: the factor graph's :class:`~dcgait.factor_graph.Scorer`.
    """

    def __init__(self, encoder: ContextEncoder, scorer: Scorer) -> None:
        super().__init__()
        self.encoder = encoder
        self.scorer = scorer

    @classmethod
    def from_model(cls, model: FactorGraph) -> ContextScorer:
        """The model's spec encoder and its weights folded in float64 (``model`` is not
        modified; see the module docstring for why float64)."""
        return cls(model.spec.encoder(), copy.deepcopy(model).to(torch.float64).scorer())

    def forward(self, lengths: Tensor, obstacle_height: Tensor, behavior: Tensor,
                actuation: Tensor | None = None) -> Tensor:
        """Score every level of every parameter.

        Args:
            lengths: ``B x 6 x 3`` leg lengths (legs LF..RB x coxa, femur, tibia), metres.
            obstacle_height: ``B`` metres.
            behavior: ``B`` long, index into the spec's behaviors.
            actuation: ``B x 6 x 3 x 2`` (torque fraction, locked angle) of every joint, or
                ``None`` for intact robots (:meth:`~dcgait.robot.Morphology.actuation`).

        Returns:
            ``B x 48 x L`` log-probabilities of a true correspondence.
        """
        return self.scorer(self.encoder(lengths, obstacle_height, behavior, actuation))


class LookupScorer(torch.nn.Module):
    r"""Context to :math:`\log p(\phi = \text{true} \mid p, l, x)` without the context vector.

    The same function as :class:`ContextScorer`, for one query a fraction of its memory
    traffic. Every context feature is a threshold test, and the tests of one quantity (a leg's
    femur, a joint's torque fraction, the obstacle height) form a *family* whose true tests
    are a prefix of its thresholds in order; the folded table's columns of a family are
    therefore summed in that order once, here, and a query adds one precomputed row per
    family — the row of its *bin*, the number of the family's tests it passes (bin 0 a row of
    zeros) — instead of multiplying the whole ``(48 L) x C`` table (1 MB in float64, which
    also evicts the rest of the query from the cache).

    Args:
        spec: the model's features.
        scorer: its folded :class:`~dcgait.factor_graph.Scorer` (float64).

    Attributes:
        rows: ``R x 48 L`` float64: row 0 zeros, then per family a row of zeros (bin 0) and
            the cumulative sums of its columns of the folded table, one row per bin ``>= 1``
            (the behaviors' rows: each behavior's column alone).
    """

    def __init__(self, spec: FeatureSpec, scorer: Scorer) -> None:
        super().__init__()
        table = scorer.table
        num_params, num_levels, num_features = table.shape
        columns = table.reshape(num_params * num_levels, num_features).T  # C x 48 L
        tolerance = THRESHOLD_TOLERANCE
        zero = torch.zeros(1, columns.shape[1], dtype=columns.dtype)
        blocks: list[Tensor] = [zero]
        start = 1

        def family(rows: Tensor) -> int:
            """Append a family's rows after a zero row (bin 0 adds nothing); the index of the
            zero row, which bin ``b`` is read ``b`` rows after."""
            nonlocal start
            blocks.extend([zero, rows])
            start += 1 + len(rows)
            return start - 1 - len(rows)

        def cumulative(*orders: list[int]) -> Tensor:
            """A family's rows: cumulative sums over ``orders`` (the columns of tests that
            come true together, each in order)."""
            return sum(columns[order].cumsum(0) for order in orders)

        groups = spec.context_groups()  # feature indices of each family, by kind

        def sorted_by(thresholds, indices: list[int], reverse: bool = False) -> list[int]:
            """``indices`` (one per threshold) in the order in which their tests come true."""
            order = sorted(range(len(thresholds)), key=lambda i: thresholds[i], reverse=reverse)
            return [indices[i] for i in order]

        # Every family but the damage ones is a column of one B x C matrix of values: first
        # the leg families, leg by leg, each linear in (coxa, femur, tibia, sqrt(tibia^2 -
        # shortest^2)) of its leg (the closed form of analytic_leg_features), then the three
        # quantities of the whole robot: depth (the shortest tibia: the six legs' depth tests
        # are one family), the obstacle height and the behavior. The behavior is categorical:
        # its cuts are 0, 1, ... (less a half), so behavior b is bin b + 1, whose row is b's
        # column alone. A quantity without tests has cuts +inf: bin 0, row 0.
        sweep = 2.0 * _SIN_HALF_COXA_SWEEP
        linear = {"coxa": [1.0, 0, 0, 0], "femur": [0, 1.0, 0, 0], "tibia": [0, 0, 1.0, 0],
                  "reach": [1.0, 1.0, 1.0, 0], "extent": [sweep, sweep, 0, sweep]}
        leg_cells: list[tuple[int, str, list[float], int]] = []  # (leg, name, cuts, base)
        depth: tuple[list[float], int] = ([], 0)  # (cuts, base)
        for name, tests in spec.leg_thresholds.items():
            if not tests:
                continue
            indices = groups[f"leg_{name}"]  # leg by leg
            per_leg = [indices[leg * len(tests):(leg + 1) * len(tests)]
                       for leg in range(NUM_LEGS)]
            cuts = [t - tolerance for t in sorted(tests)]
            if name == "depth":
                depth = (cuts, family(cumulative(*(sorted_by(tests, part) for part in per_leg))))
            else:
                leg_cells.extend((leg, name, cuts, family(cumulative(sorted_by(tests, part))))
                                 for leg, part in enumerate(per_leg))
        heights = list(spec.obstacle_heights)
        robot_cells = [depth, ([t - tolerance for t in sorted(heights)], family(cumulative(
            sorted_by(heights, groups["obstacle_height"]))) if heights else 0),
            ([b - 0.5 for b in range(len(spec.behaviors))], family(columns[groups["behavior"]]))]
        leg_cells.sort(key=lambda cell: cell[0])  # leg by leg, stable
        all_cuts = [cell[2] for cell in leg_cells] + [cell[0] for cell in robot_cells]
        cut = torch.full((len(all_cuts), max(1, *map(len, all_cuts))), math.inf,
                         dtype=torch.float64)
        for c, cuts in enumerate(all_cuts):
            cut[c, :len(cuts)] = torch.tensor(cuts, dtype=torch.float64)
        width = len(linear["coxa"])
        value_map = torch.zeros(NUM_LEGS * width, len(leg_cells), dtype=torch.float64)
        for c, (leg, name, _, _) in enumerate(leg_cells):
            value_map[leg * width:(leg + 1) * width, c] = torch.tensor(linear[name])
        self.register_buffer("cut", cut)
        self.register_buffer("family_base", torch.tensor(
            [cell[3] for cell in leg_cells] + [cell[1] for cell in robot_cells]))
        self.register_buffer("value_map", value_map)
        torque, locked = (spec.damage_thresholds[t] for t in DAMAGE_TESTS)
        self.damage = bool(torque or locked)
        self.register_buffer("torque_cut", torch.tensor(sorted(torque, reverse=True),
                                                        dtype=torch.float64) + tolerance)
        self.register_buffer("locked_cut", torch.tensor(sorted(locked),
                                                        dtype=torch.float64) - tolerance)
        weak_base, locked_base = [0] * NUM_JOINTS, [0] * NUM_JOINTS
        for thresholds, test, base, reverse in ((torque, "torque", weak_base, True),
                                                (locked, "locked_angle", locked_base, False)):
            # a joint is weak at every torque threshold at or above its fraction
            indices = groups.get(f"damage_{test}", [])  # joint by joint
            for joint in range(NUM_JOINTS if thresholds else 0):
                base[joint] = family(cumulative(sorted_by(thresholds, indices[
                    joint * len(thresholds):(joint + 1) * len(thresholds)], reverse)))
        self.register_buffer("weak_base", torch.tensor(weak_base, dtype=torch.long))
        self.register_buffer("locked_base", torch.tensor(locked_base, dtype=torch.long))
        self.register_buffer("rows", torch.cat(blocks).contiguous())
        self.register_buffer("one_bag", torch.zeros(1, dtype=torch.long))
        self.tolerance = tolerance
        self.num_params, self.num_levels, self.num_joints = num_params, num_levels, NUM_JOINTS

    def forward(self, lengths: Tensor, obstacle_height: Tensor, behavior: Tensor,
                actuation: Tensor | None = None) -> Tensor:
        """As :meth:`ContextScorer.forward`: ``B x 48 x L`` log-probabilities."""
        x = lengths.to(torch.float64)
        tibia = x.narrow(2, 2, 1)
        shortest = tibia.amin(1, keepdim=True)
        legs = torch.cat([x, torch.sqrt((tibia - shortest) * (tibia + shortest))], dim=2)
        # cat promotes the height and the behavior index to float64, exactly
        values = torch.cat([torch.matmul(legs.flatten(1), self.value_map), shortest.view(-1, 1),
                            obstacle_height.view(-1, 1), behavior.view(-1, 1)], dim=1)
        bins = (values.unsqueeze(-1) >= self.cut).sum(-1)
        index = bins + self.family_base
        if index.size(0) > 1:
            # A batch reads bin 0 as the padding row, which the bag skips (fewer rows to add);
            # one context adds the zero rows and saves the op. The sums are the same.
            index = torch.where(bins > 0, index, 0)
        if self.damage:
            if actuation is None:
                torque = torch.ones(lengths.size(0), self.num_joints, dtype=torch.float64)
                angle = torch.zeros(lengths.size(0), self.num_joints, dtype=torch.float64)
            else:
                joints = actuation.to(torch.float64).reshape(-1, self.num_joints, 2)
                torque, angle = joints.select(2, 0), joints.select(2, 1)
            weak_bin = (torque.unsqueeze(-1) <= self.torque_cut).sum(-1)
            locked_bin = ((angle.unsqueeze(-1) >= self.locked_cut).sum(-1)
                          * (torque <= self.tolerance))
            index = torch.cat([index, weak_bin + self.weak_base, locked_bin + self.locked_base],
                              dim=1)
        # torch.embedding_bag itself (mode 0 = sum), without the functional's argument checks
        offsets = (self.one_bag if index.size(0) == 1 else  # one context: no arange to make
                   torch.arange(0, index.numel(), index.size(1), device=index.device))
        logit = torch.embedding_bag(self.rows, index.view(-1), offsets, False, 0, False, None,
                                    False, 0)[0]
        if logit.size(0) > 1:
            # In place and 32 contexts (a quarter MB) at a time: a batch-sized output and
            # buffer would be fresh pages to fault in on every call, a third of its time.
            buffer = torch.empty(0, dtype=logit.dtype, device=logit.device)
            for start in range(0, logit.size(0), 32):
                part = logit.narrow(0, start, min(32, logit.size(0) - start))
                torch.ops.aten.log_sigmoid_forward(part, output=part, buffer=buffer)
            return logit.view(-1, self.num_params, self.num_levels)
        return F.logsigmoid(logit).view(-1, self.num_params, self.num_levels)


class RobotInference(torch.nn.Module):
    """The whole online query, context to beams, as one fixed-shape scriptable module.

    Every call validates its inputs first (:meth:`check_inputs`, a few microseconds): a
    wrong shape or dtype, a non-finite value, a length, height, behavior index or actuation
    outside its bound raises one line naming the input, the offending entry and the bound,
    the same from Python and from C++ (``torch::jit::load``), where dcgait is not there to
    check. The bounds are the module's attributes.

    Args:
        model: the trained factor graph, folded by :meth:`ContextScorer.from_model`.
        discretization: maps levels to parameter values; as many levels as the model's spec.
        width: the beam width (the paper's 8).

    Attributes:
        scoring: :class:`LookupScorer` (the function of :class:`ContextScorer`).
        search: :class:`~dcgait.search.BeamSearch` of ``width``.
        level_values: ``48 x L`` float64 buffer, the value of every level of every parameter.
        behaviors: the spec's behavior names; ``behavior`` indexes this list.
        param_names: the 48 parameter names in output order (``a0, b0, k0_0, …``).
        max_obstacle_height: upper end of the obstacle-height domain, metres.
        min_length, max_length: the bounds of every leg length, metres.
        leg_names, link_names: the rows and columns of ``lengths`` (for the messages).
        joint_limits: ``3 x 2`` float64 buffer, (lower, upper) angle of coxa, femur and tibia
            joints, radians: the range of a locked joint's angle in ``actuation``.
        actuation_low, actuation_high: ``3 x 2`` float64 buffers, the bounds of ``actuation``
            per link: torque fraction in ``[0, 1]``, locked angle within the joint limits.
        beam_width: ``width``.

    Raises:
        ValueError: when the discretization's levels differ from the spec's.

    Example:
        >>> from dcgait.features import FeatureSpec
        >>> spec = FeatureSpec({"levels": 21, "value": {"equal": list(range(21))},
        ...     "context": {"behaviors": ["walk"], "obstacle_height": [0.02], "leg": {}}})
        >>> module = RobotInference(FactorGraph(spec), Discretization())
        >>> params, log_likelihood = module(torch.full((2, 6, 3), 0.1), torch.zeros(2),
        ...                                 torch.zeros(2, dtype=torch.long))
        >>> params.shape, log_likelihood.shape
        (torch.Size([2, 8, 48]), torch.Size([2, 8]))
    """

    def __init__(self, model: FactorGraph, discretization: Discretization,
                 width: int = 8) -> None:
        super().__init__()
        spec = model.spec
        if discretization.levels != spec.levels:
            raise ValueError(f"robot inference: discretization has {discretization.levels} "
                             f"levels but the features expect {spec.levels}")
        self.scoring = LookupScorer(spec, ContextScorer.from_model(model).scorer)
        self.search = BeamSearch(width)
        values = discretization.values.to(torch.float64).contiguous()
        self.register_buffer("level_values", values)
        # Flat offsets of each parameter's row, so one `take` maps B x R x 48 levels to values.
        self.register_buffer("level_offsets", torch.arange(NUM_PARAMS) * values.shape[1])
        self.behaviors = list(spec.behaviors)
        self.param_names = param_names()
        self.max_obstacle_height = MAX_OBSTACLE_HEIGHT
        self.min_length, self.max_length = MIN_LENGTH, MAX_LENGTH
        self.leg_names, self.link_names = list(LEG_NAMES), list(LINKS)
        self.register_buffer("joint_limits", torch.tensor([JOINT_LIMITS[link] for link in LINKS],
                                                          dtype=torch.float64))
        self.register_buffer("actuation_low", torch.stack(
            [torch.zeros(len(LINKS), dtype=torch.float64), self.joint_limits[:, 0]], dim=1))
        self.register_buffer("actuation_high", torch.stack(
            [torch.ones(len(LINKS), dtype=torch.float64), self.joint_limits[:, 1]], dim=1))
        self.beam_width = width

    @classmethod
    def from_checkpoint(cls, path: str | Path, spec: FeatureSpec | None = None,
                        width: int = 8) -> RobotInference:
        """Build from a :func:`~dcgait.factor_graph.save_checkpoint` file.

        Raises:
            CheckpointError: one line, for a missing file or features other than ``spec``.
        """
        model, discretization, _ = load_checkpoint(path, spec)
        return cls(model, discretization, width)

    def forward(self, lengths: Tensor, obstacle_height: Tensor, behavior: Tensor,
                actuation: Tensor | None = None) -> tuple[Tensor, Tensor]:
        """Infer the ``width`` most likely parameter sets of each context.

        Args:
            lengths: ``B x 6 x 3`` leg lengths (legs LF..RB x coxa, femur, tibia), metres.
            obstacle_height: ``B`` metres, in ``[0, max_obstacle_height]``.
            behavior: ``B`` long, index into :attr:`behaviors`.
            actuation: ``B x 6 x 3 x 2`` (torque fraction, locked angle) per joint, or
                ``None`` for intact robots.

        Returns:
            ``params`` (``B x width x 48`` float64, parameter values in :attr:`param_names`
            order) and ``log_likelihood`` (``B x width`` float64), best first.
        """
        self.check_inputs(lengths, obstacle_height, behavior, actuation)
        levels, log_likelihood = self.search.search_owned(
            self.scoring(lengths, obstacle_height, behavior, actuation))
        return torch.take(self.level_values, levels + self.level_offsets), log_likelihood

    @torch.jit.export
    def check_inputs(self, lengths: Tensor, obstacle_height: Tensor, behavior: Tensor,
                     actuation: Tensor | None = None) -> None:
        """Raise ``ValueError`` (one line: the input, the entry, the bound) unless the inputs
        are what :meth:`forward` documents."""
        if lengths.dim() != 3 or lengths.size(1) != 6 or lengths.size(2) != 3:
            raise ValueError("lengths: shape " + str(lengths.shape) + ", expected B x 6 x 3 "
                             "(legs LF..RB x coxa, femur, tibia), metres")
        if not lengths.is_floating_point():
            raise ValueError("lengths: an integer tensor, expected float64 or float32 metres")
        batch = lengths.size(0)
        if obstacle_height.dim() != 1 or obstacle_height.size(0) != batch:
            raise ValueError("obstacle_height: shape " + str(obstacle_height.shape)
                             + ", expected " + str(batch) + " (one height per context)")
        if not obstacle_height.is_floating_point():
            raise ValueError("obstacle_height: an integer tensor, expected float64 or float32 "
                             "metres")
        if behavior.dim() != 1 or behavior.size(0) != batch:
            raise ValueError("behavior: shape " + str(behavior.shape) + ", expected "
                             + str(batch) + " (one index per context)")
        if behavior.dtype != torch.long:
            raise ValueError("behavior: expected an int64 tensor of indices into "
                             + str(self.behaviors))
        if batch > 0:
            # One reduction per input on the good path; NaN propagates through it and fails
            # both comparisons. The entry and its bound are found only to raise.
            low, high = torch.aminmax(lengths)
            if not (float(low) >= self.min_length and float(high) <= self.max_length):
                self._raise_lengths(lengths)
            low, high = torch.aminmax(obstacle_height)
            if not (float(low) >= 0.0 and float(high) <= self.max_obstacle_height):
                self._raise_height(obstacle_height)
            low, high = torch.aminmax(behavior)
            if int(low) < 0 or int(high) >= len(self.behaviors):
                bad = (behavior < 0) | (behavior >= len(self.behaviors))
                b = int(bad.nonzero()[0, 0])
                raise ValueError("behavior[" + str(b) + "] = " + str(int(behavior[b]))
                                 + " is not an index into " + str(self.behaviors))
        if actuation is not None:
            self._check_actuation(actuation, batch)

    def _raise_lengths(self, lengths: Tensor) -> None:
        bad = ~((lengths >= self.min_length) & (lengths <= self.max_length))
        b, leg, link = _first(bad)
        raise ValueError("lengths[" + str(b) + ", " + str(leg) + ", " + str(link) + "] ("
                         + self.leg_names[leg] + " " + self.link_names[link] + ") = "
                         + _fmt(float(lengths[b, leg, link])) + " is outside ["
                         + _fmt(self.min_length) + ", " + _fmt(self.max_length) + "] m")

    def _raise_height(self, obstacle_height: Tensor) -> None:
        bad = ~((obstacle_height >= 0.0) & (obstacle_height <= self.max_obstacle_height))
        b = int(bad.nonzero()[0, 0])
        raise ValueError("obstacle_height[" + str(b) + "] = " + _fmt(float(obstacle_height[b]))
                         + " is outside [0.0, " + _fmt(self.max_obstacle_height) + "] m")

    def _check_actuation(self, actuation: Tensor, batch: int) -> None:
        if (actuation.dim() != 4 or actuation.size(0) != batch or actuation.size(1) != 6
                or actuation.size(2) != 3 or actuation.size(3) != 2):
            raise ValueError("actuation: shape " + str(actuation.shape) + ", expected "
                             + str(batch) + " x 6 x 3 x 2 (torque fraction, locked angle)")
        if not actuation.is_floating_point():
            raise ValueError("actuation: an integer tensor, expected float64 or float32")
        # 3 x 2 bounds of (torque fraction, locked angle) per link; NaN fails them too.
        if bool(((actuation >= self.actuation_low) & (actuation <= self.actuation_high)).all()):
            return
        fraction, angle = actuation[..., 0], actuation[..., 1]
        bad = ~((fraction >= 0.0) & (fraction <= 1.0))
        if bool(bad.any()):
            b, leg, link = _first(bad)
            raise ValueError("actuation[" + str(b) + ", " + str(leg) + ", " + str(link)
                             + ", 0] (" + self.leg_names[leg] + " " + self.link_names[link]
                             + " torque fraction) = " + _fmt(float(fraction[b, leg, link]))
                             + " is outside [0.0, 1.0]")
        low, high = self.joint_limits[:, 0], self.joint_limits[:, 1]
        bad = ~((angle >= low) & (angle <= high))
        if bool(bad.any()):
            b, leg, link = _first(bad)
            raise ValueError("actuation[" + str(b) + ", " + str(leg) + ", " + str(link)
                             + ", 1] (" + self.leg_names[leg] + " " + self.link_names[link]
                             + " locked angle) = " + _fmt(float(angle[b, leg, link]))
                             + " is outside [" + _fmt(float(low[link])) + ", "
                             + _fmt(float(high[link])) + "] rad")


def _fmt(x: float) -> str:
    """``x`` with at most 4 decimals, as a person would write it (TorchScript's ``str`` of a
    float prints 17 digits)."""
    if math.isnan(x) or math.isinf(x) or abs(x) >= 1e9:
        return str(x)
    scaled = int(round(abs(x) * 10000.0))
    text = str(scaled // 10000)
    fraction = str(10000 + scaled % 10000)[1:]  # zero-padded to 4 digits
    while fraction.endswith("0"):
        fraction = fraction[:-1]
    return ("-" if x < 0 and scaled > 0 else "") + text + ("." + fraction if fraction else "")


def _first(bad: Tensor) -> tuple[int, int, int]:
    """The index of the first true entry of a ``B x 6 x 3`` mask."""
    where = bad.nonzero()[0]
    return int(where[0]), int(where[1]), int(where[2])


def query_beams(model_or_checkpoint: RobotInference | FactorGraph | str | Path,
                morphology: Morphology | Tensor, obstacle_height: float,
                behavior: str = "walk", width: int = 8) -> tuple[Tensor, Tensor]:
    """Validate one context and infer its beams (the Python side of :class:`RobotInference`).

    Args:
        model_or_checkpoint: a :class:`RobotInference` (eager, scripted or loaded with
            ``torch.jit.load``; its width must be ``width``), a :class:`FactorGraph`, or a
            checkpoint path. The latter two are folded on every call: build a
            :class:`RobotInference` once for many queries.
        morphology: a :class:`~dcgait.robot.Morphology` (with its faults, if damaged) or its
            ``6 x 3`` leg lengths (coxa, femur, tibia per leg; metres; intact).
        obstacle_height: metres, in ``[0, 0.1]``.
        behavior: one of the model's behaviors.
        width: the beam width.

    Returns:
        ``params`` (``width x 48`` float64) and ``log_likelihood`` (``width``), best first.

    Raises:
        ValueError: one line, for lengths of the wrong shape or outside
            ``[0.005, 0.5]`` m, a height outside the domain, an unknown behavior, a bad width
            or checkpoint.
    """
    module = _inference_module(model_or_checkpoint, width)
    lengths = _query_lengths(morphology)
    actuation = (morphology.actuation() if isinstance(morphology, Morphology)
                 else Morphology.from_lengths("query", lengths).actuation())
    height = validate_height(obstacle_height, float(module.max_obstacle_height))
    behaviors = list(module.behaviors)
    if behavior not in behaviors:
        raise ValueError(f"context: behavior={behavior!r} is not one of {behaviors}")
    with torch.no_grad():
        params, log_likelihood = module(lengths.unsqueeze(0),
                                        torch.tensor([height], dtype=torch.float64),
                                        torch.tensor([behaviors.index(behavior)]),
                                        actuation.unsqueeze(0))
    return params[0], log_likelihood[0]


def export_torchscript(checkpoint_path: str | Path, out_path: str | Path,
                       spec: FeatureSpec | None = None, width: int = 8,
                       provenance: Mapping | None = None) -> tuple[Path, Path]:
    """Script the whole query and the CPG, for a robot that has torch but not dcgait.

    Writes ``out_path`` (:class:`RobotInference`, extra files ``feature_spec.json``,
    ``discretization.json``, ``provenance.json``, ``context.md``) and ``cpg.pt`` beside it
    (the scripted :class:`~dcgait.cpg.CPG` with the constants the library's gaits were learned
    with, from the checkpoint's provenance, else the defaults; extra files ``cpg.json``,
    ``joint_targets.md``). Both are written atomically (temporary file, then rename).

    Args:
        checkpoint_path: a :func:`~dcgait.factor_graph.save_checkpoint` file.
        out_path: where to write the inference module, e.g. ``robot_inference.pt``.
        spec: the features the caller expects; a checkpoint of other features is an error.
        width: the beam width.
        provenance: plain data about this export run (config, code revision), stored in
            ``provenance.json`` under ``export``.

    Returns:
        The paths of the inference module and of ``cpg.pt``.

    Raises:
        CheckpointError: one line, for a missing or foreign checkpoint or other features.
        ValueError: for a bad width or CPG constants.
    """
    model, discretization, record = _load(checkpoint_path, spec, provenance)
    module = RobotInference(model, discretization, width)
    record["beam_width"] = width
    cpg, constants, source = _cpg(record["training"])
    out_path = Path(out_path)
    cpg_path = out_path.with_name("cpg.pt")
    extra = _documentation(model.spec, discretization, record, out_path.name, width)
    cpg_extra = {
        "cpg.json": json.dumps({"constants": constants, "source": source,
                                **_rates(record["training"]),
                                "joints": joint_names(), "joint_limits": JOINT_LIMITS,
                                "joint_velocity": JOINT_VELOCITY}, indent=2),
        "joint_targets.md": _joint_targets_md(cpg, source),
    }
    with warnings.catch_warnings():
        # TorchScript is deprecated since torch 2.9 and warns on every call, but it is the
        # format the robot runs (docs/design.md); the torch.export program is the forward path.
        warnings.filterwarnings("ignore", _TORCHSCRIPT_DEPRECATED, DeprecationWarning)
        scripted = torch.jit.script(module)
        scripted_cpg = torch.jit.script(cpg)
        atomic_write(out_path, lambda f: torch.jit.save(scripted, f, _extra_files=extra))
        atomic_write(cpg_path, lambda f: torch.jit.save(scripted_cpg, f,
                                                        _extra_files=cpg_extra))
    return out_path, cpg_path


def export_program(checkpoint_path: str | Path, out_path: str | Path,
                   spec: FeatureSpec | None = None,
                   provenance: Mapping | None = None) -> Path:
    """Export the scoring function (:class:`ContextScorer`) as a ``torch.export`` program.

    The program maps ``lengths`` (``B x 6 x 3``), ``obstacle_height`` (``B``), ``behavior``
    (``B`` long) and, when the features have damage tests, ``actuation`` (``B x 6 x 3 x 2``)
    to ``log_p_true`` (``B x 48 x L`` float64) with a dynamic batch size; load it
    with ``torch.export.load(path).module()``. Beam search stays outside: it is
    :class:`~dcgait.search.BeamSearch` (or any exact top-k) on the result. Extra files as
    :func:`export_torchscript`'s inference module; written atomically.

    Args:
        checkpoint_path: a :func:`~dcgait.factor_graph.save_checkpoint` file.
        out_path: e.g. ``scoring_program.pt2``.
        spec: the features the caller expects; a checkpoint of other features is an error.
        provenance: plain data about this export run, stored under ``export``.

    Returns:
        ``out_path``.

    Raises:
        CheckpointError: one line, for a missing or foreign checkpoint or other features.
    """
    model, discretization, record = _load(checkpoint_path, spec, provenance)
    out_path = Path(out_path)
    actuation = torch.stack([torch.ones(2, 6, 3), torch.zeros(2, 6, 3)], dim=-1)
    example = (torch.full((2, 6, 3), 0.1, dtype=torch.float64),
               torch.zeros(2, dtype=torch.float64), torch.zeros(2, dtype=torch.long),
               actuation.to(torch.float64))
    if not any(model.spec.damage_thresholds.values()):
        example = example[:3]  # features blind to damage: the paper's three inputs
    batch = torch.export.Dim("batch", min=1)
    program = torch.export.export(ContextScorer.from_model(model), example,
                                  dynamic_shapes=({0: batch},) * len(example))
    extra = _documentation(model.spec, discretization, record, out_path.name)
    atomic_write(out_path, lambda f: torch.export.save(program, f, extra_files=extra))
    return out_path


def _load(checkpoint_path: str | Path, spec: FeatureSpec | None, provenance: Mapping | None,
          ) -> tuple[FactorGraph, Discretization, dict]:
    """A checkpoint's model and discretization, and the provenance record of its artifacts."""
    path = Path(checkpoint_path)
    model, discretization, training = load_checkpoint(path, spec)
    record = {"format": ARTIFACT_FORMAT, "version": ARTIFACT_VERSION,
              "checkpoint": str(path.resolve()), "checkpoint_sha256": file_sha256(path),
              "torch": torch.__version__, "dtype": "float64",
              "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
              "export": dict(provenance or {}), "training": training}
    try:
        json.dumps(record)
    except TypeError as e:
        raise ValueError(f"export provenance must be plain data: {e}") from None
    return model, discretization, record


def _inference_module(model_or_checkpoint, width: int) -> torch.nn.Module:
    if not is_int(width) or width < 1:
        raise ValueError(f"width must be a positive int, got {width!r}")
    if isinstance(model_or_checkpoint, (str, os.PathLike)):
        return RobotInference.from_checkpoint(model_or_checkpoint, width=width)
    if isinstance(model_or_checkpoint, FactorGraph):
        return RobotInference(model_or_checkpoint, Discretization(model_or_checkpoint.spec.levels),
                              width)
    module = model_or_checkpoint
    if not all(hasattr(module, a) for a in ("behaviors", "max_obstacle_height", "beam_width")):
        raise ValueError(f"expected a RobotInference (or its TorchScript), a FactorGraph or a "
                         f"checkpoint path, got {type(module).__name__}")
    if int(module.beam_width) != width:
        raise ValueError(f"the inference module searches width {module.beam_width}, not "
                         f"{width}; build or export one of width {width}")
    return module


def _query_lengths(morphology: Morphology | Tensor) -> Tensor:
    if isinstance(morphology, Morphology):
        return morphology.lengths()
    try:
        lengths = torch.as_tensor(morphology, dtype=torch.float64)
    except (TypeError, ValueError, RuntimeError):
        raise ValueError(f"context: lengths {morphology!r} are not a 6 x 3 array of "
                         f"numbers (metres)") from None
    if lengths.shape != (6, 3):
        raise ValueError(f"context: lengths have shape {tuple(lengths.shape)}, expected 6 x 3 "
                         f"(legs {', '.join(LEG_NAMES)} x {', '.join(LINKS)})")
    # Morphology names the leg and link of a length outside [MIN_LENGTH, MAX_LENGTH].
    return Morphology.from_lengths("query", lengths).lengths()


def _cpg(training: Mapping) -> tuple[CPG, dict, str]:
    """The CPG of the checkpoint's config, else of its library's, else of the defaults; with
    its constants and where they came from.

    The robot must run the oscillators the GA ran when it found the library's gaits, or the
    inferred parameters mean something else; the library's provenance records them.
    """
    sources = (("checkpoint config", training.get("config")),
               ("library config", (training.get("library_provenance") or {}).get("config")))
    for source, config in sources:
        if isinstance(config, Mapping) and isinstance(config.get("cpg"), Mapping):
            constants = dict(config["cpg"])
            try:
                return CPG(**constants), constants, f"{source} (checkpoint provenance)"
            except TypeError as e:
                raise CheckpointError(f"checkpoint provenance: {source} cpg {constants}: "
                                      f"{e}") from None
    cpg = CPG()
    constants = {name: getattr(cpg, name)
                 for name in ("omega", "gamma", "lam", "saturation", "n", "cx", "cy")}
    return cpg, constants, "dcgait.cpg.CPG defaults (the checkpoint records no cpg config)"


def _rates(training: Mapping) -> dict:
    """The control rate and CPG substeps the library's gaits were simulated at, if recorded."""
    config = (training.get("library_provenance") or {}).get("config") or {}
    sim = config.get("sim") or {}
    return {"control_hz": sim.get("control_hz"), "cpg_substeps": sim.get("cpg_substeps")}


def _documentation(spec: FeatureSpec, discretization: Discretization, record: dict,
                   artifact: str, width: int | None = None) -> dict[str, str]:
    """The extra files: feature spec, discretization, provenance and ``context.md``, of the
    inference module of beam ``width`` or, with ``width=None``, of the scoring program."""
    return {"feature_spec.json": json.dumps(spec.to_dict(), indent=2),
            "discretization.json": json.dumps(discretization.to_dict(), indent=2),
            "provenance.json": json.dumps(record | {"artifact": artifact}, indent=2),
            "context.md": _context_md(spec, artifact, width)}


def _context_md(spec: FeatureSpec, artifact: str, width: int | None) -> str:
    num_behaviors, num_heights = len(spec.behaviors), len(spec.obstacle_heights)
    per_leg = sum(len(t) for t in spec.leg_thresholds.values())
    legs = "\n".join(f"   - `{column} >= t`, t in {list(thresholds)}"
                      for column, thresholds in spec.leg_thresholds.items())
    per_joint = sum(len(t) for t in spec.damage_thresholds.values())
    damage = "".join(
        [f"\n   - `torque fraction <= t`, t in {list(spec.damage_thresholds['torque'])}"
         if spec.damage_thresholds["torque"] else "",
         f"\n   - `locked at an angle >= t` rad, t in "
         f"{list(spec.damage_thresholds['locked_angle'])}"
         if spec.damage_thresholds["locked_angle"] else ""]) or \
        ": none (these features do not see damage)"
    shape = f"B x 48 x {spec.levels}"
    if width is None:
        usage = (f'    program = torch.export.load("{artifact}").module()\n'
                 f"    log_p_true = program(lengths, obstacle_height, behavior"
                 f"{', actuation' if per_joint else ''})  # {shape}")
        outputs = (f"- `log_p_true`: {shape} float64, log p(phi = true | parameter p at level "
                   f"l, context) (eq. 8).\n  The beams are the exact top-k joint assignments "
                   f"of these independent factors\n  (robot_inference.pt's beam search); level "
                   f"l of parameter p has value `linspace(lo, hi, levels)[l]`\n  of p's kind "
                   f"(`discretization.json`).")
    else:
        usage = (f'    module = torch.jit.load("{artifact}")\n'
                 f"    torch.set_num_threads(1)  # a query is ~80 small ops: no pool\n"
                 f"    with torch.inference_mode():  # C++: c10::InferenceMode (no_grad: +20 %)\n"
                 f"        params, log_likelihood = module(lengths, obstacle_height, behavior)\n"
                 f"    # a damaged robot: module(lengths, obstacle_height, behavior, actuation)")
        outputs = (f"- `params`: B x {width} x 48 float64, the {width} most likely parameter "
                   f"sets (exact top-{width}), best first.\n  Per leg i: `a_i, b_i, K[i,0..5]` "
                   f"(`module.param_names`); each value is a level of `discretization.json`.\n"
                   f"  Run them with `cpg.pt` (its `joint_targets.md`).\n"
                   f"- `log_likelihood`: B x {width} float64, sum over p of "
                   f"log p(phi_p = true | p, level, context); descending.")
    return f"""# {artifact}: context in, {"beams" if width else "factor scores"} out

Needs torch only, not dcgait:

{usage}

## Inputs (batch B)

{"The module checks every call's inputs against these bounds (its attributes `min_length`, "
 "`max_length`, `max_obstacle_height`, `joint_limits`) and raises one line naming the input "
 "and the bound, e.g. `lengths[0, 4, 2] (RM tibia) = -0.12 is outside [0.005, 0.5] m`." if width
 else "The program does not check its inputs: keep them inside these bounds."}

- `lengths`: B x 6 x 3 float, metres; rows are legs {", ".join(LEG_NAMES)}, columns
  {", ".join(LINKS)} (the paper's L_x1, L_x2, L_x3), each in [{MIN_LENGTH}, {MAX_LENGTH}].
- `obstacle_height`: B float, metres, in [0, {MAX_OBSTACLE_HEIGHT}].
- `behavior`: B int64, index into the behaviors: {", ".join(
        f"{i} = {b}" for i, b in enumerate(spec.behaviors))}.
- `actuation`: B x 6 x 3 x 2 float (optional for the TorchScript module; an input of the
  program only when the features have damage tests): per joint (legs as above, joints
  {", ".join(LINKS)}) the torque fraction its motor still gives (1 intact, 0 locked)
  and, for a locked joint, its angle in radians (0 otherwise).

## Context features (C = {spec.counts[3]} booleans, computed inside, in this order)

1. behavior one-hot ({num_behaviors})
2. `obstacle_height >= t` ({num_heights}), t in {list(spec.obstacle_heights)} m
3. per leg, legs {", ".join(LEG_NAMES)} in turn ({per_leg} each), on the leg's analytic
   features (dcgait.robot.analytic_leg_features), metres:
{legs or "   - none"}
4. per joint, LF coxa, LF femur, ..., RB tibia in turn ({per_joint} each){damage}

Thresholds hold within 1e-6. `feature_spec.json` is the full spec
(`dcgait.features.FeatureSpec.from_dict`).

## Outputs

{outputs}
"""


def _joint_targets_md(cpg: CPG, source: str) -> str:
    return f"""# cpg.pt: CPG parameters to joint targets (eqs. 1-3)

    cpg = torch.jit.load("cpg.pt")
    x, y = cpg.integrate(params, steps, dt)   # params B x 48 (one beam each); B x (steps+1) x 6
    q = cpg.joint_targets(x, y)               # B x (steps+1) x 18 radians

Constants ({source}):
{cpg.extra_repr()}. `cpg.json` lists them, the control rate and the CPG substeps the gaits
were learned at: integrate `steps * cpg_substeps` fixed RK4 steps of
dt = 1 / (control_hz * cpg_substeps) and send every `cpg_substeps`-th state as the targets
of one control period (the fastest cycles need the finer step; see dcgait/cpg.py). Without
`x0, y0` every leg i starts on its limit cycle at phase 2 pi i / 6.

`joint_targets` maps each leg i's oscillator to its three joints, in URDF order
leg0_coxa, leg0_femur, leg0_tibia, leg1_coxa, ... (legs {', '.join(LEG_NAMES)}):

- coxa  = -side_i * {cpg.stride_scale} * (x_i - cx), side = {cpg.side_sign} (left -1, right +1)
- femur = {cpg.lift_scale} * (max(y_i, cy) - cy): only the upper half-cycle lifts the foot
- tibia = femur

each clipped to its joint limits (coxa {cpg.coxa_limits}, femur {cpg.femur_limits},
tibia {cpg.tibia_limits} rad).

**The robot must add its nominal posture** to these targets (as dcgait's simulator does),
then clip to the joint limits again and limit each step to {JOINT_VELOCITY} rad/s * dt. The
nominal posture (dcgait.robot.nominal_posture) is coxa = femur = 0 and, per leg i, tibia
psi_i = arccos(min_j L_j3 / L_i3) with L_i3 leg i's tibia length, so that every foot reaches
the depth of the shortest leg (0 on a symmetric robot).
"""

