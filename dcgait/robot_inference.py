r"""The online query as modules the robot runs: context in, beams out, torch alone.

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

What :mod:`dcgait.export` writes for the robot: :class:`RobotInference` scripted, and
:class:`ContextScorer` as a ``torch.export`` program; of a gait-modes model
(:mod:`dcgait.gait_modes`), :class:`ModesInference` scripted.
"""

from __future__ import annotations

import copy
import math
from pathlib import Path

import torch
import torch.nn.functional as F
from torch import Tensor

from .cpg import NUM_PARAMS, param_names
from .factor_graph import FactorGraph, Scorer, load_checkpoint
from .features import (
    DAMAGE_TESTS,
    THRESHOLD_TOLERANCE,
    ContextEncoder,
    FeatureSpec,
    ThresholdFamily,
)
from .gait_modes import GaitModes, load_modes
from .kinematics import LEG_FEATURE_BASIS
from .robot import JOINT_LIMITS, LEG_NAMES, LINKS, MAX_LENGTH, MIN_LENGTH, NUM_JOINTS, NUM_LEGS
from .search import BeamSearch
from .sim import MAX_OBSTACLE_HEIGHT

__all__ = ["ContextScorer", "LookupScorer", "ModesInference", "RobotInference"]


class ContextScorer(torch.nn.Module):
    r"""Context to :math:`\log p(\phi = \text{true} \mid p, l, x)`: encoder and folded scorer.

    The scoring half of :class:`RobotInference`, and what
    :func:`dcgait.export.export_program` exports.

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

        def cumulative(tests: ThresholdFamily) -> int:
            """A threshold family's rows: the cumulative sums of its columns in the order its
            tests come true, summed over its copies."""
            return family(sum(columns[list(order)].cumsum(0) for order in tests.features))

        # Every family but the damage ones is a column of one B x C matrix of values: first
        # the leg families, leg by leg, each linear in (coxa, femur, tibia, sqrt(tibia^2 -
        # shortest^2)) of its leg (LEG_FEATURE_BASIS), then the three quantities of the
        # whole robot: depth (the shortest tibia), the obstacle height and the behavior. The
        # behavior is categorical: its cuts are 0, 1, ... (less a half), so behavior b is bin
        # b + 1, whose row is b's column alone. A quantity without tests has cuts +inf: bin
        # 0, row 0.
        families = spec.threshold_families()
        leg_cells: list[tuple[int, str, list[float], int]] = []  # (leg, name, cuts, base)
        robot = {"depth": ([], 0), "obstacle_height": ([], 0)}  # (cuts, base)
        for tests in families:
            if tests.quantity in DAMAGE_TESTS:
                continue
            cuts = [t - tolerance for t in tests.thresholds]
            if tests.quantity in robot:
                robot[tests.quantity] = (cuts, cumulative(tests))
            else:
                leg_cells.append((tests.part, tests.quantity, cuts, cumulative(tests)))
        robot_cells = [robot["depth"], robot["obstacle_height"],
                       ([b - 0.5 for b in range(len(spec.behaviors))],
                        family(columns[spec.context_groups()["behavior"]]))]
        leg_cells.sort(key=lambda cell: cell[0])  # leg by leg, stable
        all_cuts = [cell[2] for cell in leg_cells] + [cell[0] for cell in robot_cells]
        cut = torch.full((len(all_cuts), max(1, *map(len, all_cuts))), math.inf,
                         dtype=torch.float64)
        for c, cuts in enumerate(all_cuts):
            cut[c, :len(cuts)] = torch.tensor(cuts, dtype=torch.float64)
        width = len(LEG_FEATURE_BASIS["coxa"])
        value_map = torch.zeros(NUM_LEGS * width, len(leg_cells), dtype=torch.float64)
        for c, (leg, name, _, _) in enumerate(leg_cells):
            value_map[leg * width:(leg + 1) * width, c] = torch.tensor(LEG_FEATURE_BASIS[name])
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
        # a joint is weak at every torque threshold at or above its fraction
        base = {test: [0] * NUM_JOINTS for test in DAMAGE_TESTS}
        for tests in families:
            if tests.quantity in DAMAGE_TESTS:
                base[tests.quantity][tests.part] = cumulative(tests)
        self.register_buffer("weak_base", torch.tensor(base["torque"], dtype=torch.long))
        self.register_buffer("locked_base", torch.tensor(base["locked_angle"], dtype=torch.long))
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
        model: the trained factor graph, folded by :meth:`ContextScorer.from_model`; its
            discretization maps the beams' levels to parameter values.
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

    Example:
        >>> from dcgait.features import FeatureSpec
        >>> spec = FeatureSpec({"levels": 21, "value": {"equal": list(range(21))},
        ...     "context": {"behaviors": ["walk"], "obstacle_height": [0.02], "leg": {}}})
        >>> module = RobotInference(FactorGraph(spec))
        >>> params, log_likelihood = module(torch.full((2, 6, 3), 0.1), torch.zeros(2),
        ...                                 torch.zeros(2, dtype=torch.long))
        >>> params.shape, log_likelihood.shape
        (torch.Size([2, 8, 48]), torch.Size([2, 8]))
    """

    def __init__(self, model: FactorGraph, width: int = 8) -> None:
        super().__init__()
        spec = model.spec
        self.scoring = LookupScorer(spec, ContextScorer.from_model(model).scorer)
        self.search = BeamSearch(width)
        values = model.discretization.values.to(torch.float64).contiguous()
        self.register_buffer("level_values", values)
        # Flat offsets of each parameter's row, so one `take` maps B x R x 48 levels to values.
        self.register_buffer("level_offsets", torch.arange(NUM_PARAMS) * values.shape[1])
        self._init_bounds(spec, width)

    def _init_bounds(self, spec: FeatureSpec, width: int) -> None:
        """The attributes :meth:`check_inputs` and the robot read: the inputs' bounds, the
        behaviors, the parameter names and the beam width."""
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
        return cls(load_checkpoint(path, spec)[0], width)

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


class ModesInference(RobotInference):
    r"""The online query of a :class:`~dcgait.gait_modes.GaitModes` model as one fixed-shape
    scriptable module: :class:`RobotInference`'s inputs, checks, bounds and outputs.

    A mode's best level vectors and their factor sums do not depend on the context
    (:meth:`~dcgait.gait_modes.GaitModes.mode_beams`), so they are buffers, already decoded to
    parameter values; a query only scores the ``M`` modes and keeps the ``width`` best of the
    ``M x R`` (mode, beam) pairs, exactly :meth:`~dcgait.gait_modes.GaitModes.query` (ties,
    as there, to the lower mode, then to the mode's better beam):

    .. math::

        s_m = U_m^\top h + b_m, \qquad
        \log p(m, l \mid x) = s_m + \textstyle\sum_p \psi_p(l_p, m)
            - \log \sum_{m'} e^{s_{m'} + \log N_{m'}},

    with :math:`\log N_m` the mode's :meth:`~dcgait.gait_modes.GaitModes.log_normalizers`,
    :math:`h` the spec's :class:`~dcgait.features.ContextEncoder` and ``M`` the library's
    gaits.

    Args:
        model: the trained gait modes (not modified, but its beams of ``width`` are cached).
        width: the beam width.

    Attributes:
        encoder: the spec's :class:`~dcgait.features.ContextEncoder`.
        U, b: ``M x C`` and ``M`` float64 buffers, the context factor over the modes.
        log_normalizers: ``M`` float64 buffer.
        beam_scores: ``M x R`` float64 buffer, each mode's beams' :math:`\sum_p \psi_p`
            (``R = width``).
        beam_params: ``M x R x 48`` float64 buffer, those beams' parameter values
            (:meth:`~dcgait.gait_modes.GaitModes.decode`: a mode's own exact values where a
            beam keeps its levels).
        beams_per_mode: ``R``.
        behaviors, param_names, max_obstacle_height, min_length, max_length, leg_names,
        link_names, joint_limits, actuation_low, actuation_high, beam_width: as
        :class:`RobotInference`.
    """

    def __init__(self, model: GaitModes, width: int = 8) -> None:
        # RobotInference.__init__ folds a factor graph; of it this module keeps the bounds.
        torch.nn.Module.__init__(self)
        self.encoder = model.spec.encoder()
        with torch.no_grad():
            beam_levels, beam_scores = model.mode_beams(width)
            num_modes, beams = beam_scores.shape
            modes = torch.arange(num_modes).repeat_interleave(beams)
            beam_params = model.decode(modes, beam_levels.flatten(0, 1))
            self.register_buffer("U", model.U.detach().to(torch.float64).clone())
            self.register_buffer("b", model.b.detach().to(torch.float64).clone())
            self.register_buffer("log_normalizers", model.log_normalizers().clone())
        self.register_buffer("beam_scores", beam_scores.clone())
        self.register_buffer("beam_params", beam_params.view(num_modes, beams, NUM_PARAMS))
        self.beams_per_mode = beams
        self._init_bounds(model.spec, width)

    @classmethod
    def from_checkpoint(cls, path: str | Path, spec: FeatureSpec | None = None,
                        width: int = 8) -> ModesInference:
        """Build from a :func:`~dcgait.gait_modes.save_modes` file.

        Raises:
            CheckpointError: one line, for a missing or foreign file or features other than
                ``spec``.
        """
        return cls(load_modes(path, spec)[0], width)

    def forward(self, lengths: Tensor, obstacle_height: Tensor, behavior: Tensor,
                actuation: Tensor | None = None) -> tuple[Tensor, Tensor]:
        r"""As :meth:`RobotInference.forward`: ``params`` (``B x width x 48`` float64, each a
        mode's gait or a variant of it) and ``log_likelihood`` (``B x width``,
        :math:`\log p(m, l \mid x)`), best first."""
        self.check_inputs(lengths, obstacle_height, behavior, actuation)
        h = self.encoder(lengths, obstacle_height, behavior, actuation).to(torch.float64)
        # The operations of GaitModes.query (mixture_beams), in its order, so that the sums
        # round alike and ties break alike: by mode, then by each mode's own order (a stable
        # sort; a mode's variants tie exactly). A batch's matrix product would round a row
        # apart from that context's alone and break a near-tie the other way, so a batch
        # takes one context's product per row.
        weights = self.U.t()
        if h.size(0) <= 1:
            product = h @ weights
        else:
            product = torch.cat([h.narrow(0, i, 1) @ weights for i in range(h.size(0))])
        scores = product + self.b
        total = (scores.unsqueeze(2) + self.beam_scores).flatten(1)
        order = torch.sort(total, dim=1, descending=True, stable=True)[1]
        order = order.narrow(1, 0, min(self.beam_width, total.size(1)))
        log_z = (scores + self.log_normalizers).logsumexp(1, keepdim=True)
        return self.beam_params.flatten(0, 1)[order], total.gather(1, order) - log_z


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
