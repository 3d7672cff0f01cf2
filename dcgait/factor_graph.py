r"""The factor graph over CPG parameters: log-linear factors, queries and checkpoints.

Under DCG's conditional independence (eq. 7) every parameter :math:`p` at level :math:`l`
has its own factor over the correspondence :math:`\phi`, a log-linear model of the features
of :mod:`dcgait.features` (eq. 8):

.. math::

    s(\phi, p, l, x) = \sum_v \sum_c g_v(p, l)\, W_{\phi, v, p, c}\, h_c(x), \qquad
    \log p(\phi \mid p, l, x) = s(\phi, p, l, x) - \log \sum_{\phi'} e^{s(\phi', p, l, x)},

where :math:`g_v(p, l)` are the value features (``48 x 21 x V``), :math:`h_c(x)` the context
features (``C``) and the parameter feature :math:`[p_i = p]` selects the slice
:math:`W_{\cdot, \cdot, p, \cdot}` — the weights of the Cartesian-product features
:math:`(\phi, v, p, c)` stored factorized as ``W[2, V, P, C]``. The score is a sum over the
active features, computed by contracting the groups one at a time, never by forming a
``2 V P C`` feature vector. For inference only the difference of the two scores matters,

.. math::

    \log p(\phi = \text{true} \mid p, l, x) = -\operatorname{softplus}(-(G x)_{p, l})
    = \log \sigma((G x)_{p, l}),
    \quad G_{p, l, c} = \sum_v g_v(p, l) (W_{1, v, p, c} - W_{0, v, p, c}),

which :class:`Scorer` evaluates with one ``48·21 x C`` matrix product.

For one context, :meth:`FactorGraph.context_table` is that log-probability of every level of
every parameter (``48 x levels``), and the model answers the questions asked of it from it:
its exact beams (:meth:`~FactorGraph.beams`), beams and draws (:meth:`~FactorGraph.candidates`),
whole gaits ranked (:meth:`~FactorGraph.rank`) and refined (:meth:`~FactorGraph.refine`).
Training is :mod:`dcgait.training`; a checkpoint holds the weights, the features and the
levels (:func:`save_checkpoint`, :func:`load_checkpoint`).
"""

from __future__ import annotations

import json
from pathlib import Path

import torch
import torch.nn.functional as F
from torch import Tensor

from ._io import atomic_write
from .cpg import NUM_PARAMS, param_kinds
from .features import KINDS, Discretization, FeatureSpec
from .search import beam_search, rank_gaits, refine_gaits, table_candidates

__all__ = ["CheckpointError", "FactorGraph", "Scorer", "load_checkpoint", "save_checkpoint"]

CHECKPOINT_FORMAT = "dcgait.factor_graph"
CHECKPOINT_VERSION = 1


class CheckpointError(ValueError):
    """A checkpoint that is missing, unreadable or does not match this code or config."""


class FactorGraph(torch.nn.Module):
    """Log-linear correspondence factors of the 48 CPG parameters at every level.

    Args:
        spec: the feature groups; ``W`` has shape ``spec.counts`` = ``2 x V x P x C``.
        dtype: of ``W`` and the value-feature table.

    Attributes:
        W: ``2 x V x P x C`` weights, index ``[phi, value feature, parameter, context
            feature]``, zero at initialisation (as h2sl).
        value_features: ``48 x levels x V`` buffer of 0/1, ``spec.value_features()``.
    """

    def __init__(self, spec: FeatureSpec, dtype: torch.dtype = torch.float32) -> None:
        super().__init__()
        self.spec = spec
        self.W = torch.nn.Parameter(torch.zeros(spec.counts, dtype=dtype))
        self.register_buffer("value_features", spec.value_features(dtype))
        # A value feature of another kind never holds for a parameter, so only a third of W
        # can be active: per parameter, gather the value features of its own kind (padded,
        # for kinds with fewer, by features that are inactive for it).
        kinds = spec.value_feature_kinds()
        own = [[v for v, kind in enumerate(kinds) if kind == KINDS[k]] for k in param_kinds()]
        width = max(len(o) for o in own)
        index = torch.tensor([o + [v for v, kind in enumerate(kinds) if kind != KINDS[k]]
                              [:width - len(o)] for o, k in zip(own, param_kinds(), strict=True)])
        self.register_buffer("_value_index", index, persistent=False)
        self.register_buffer("_parameter_index", torch.arange(NUM_PARAMS).unsqueeze(1),
                             persistent=False)
        self.register_buffer("_active_values", self.value_features.gather(
            2, index.unsqueeze(1).expand(-1, spec.levels, -1)), persistent=False)

    def extra_repr(self) -> str:
        return repr(self.spec)

    def scores(self, context: Tensor) -> Tensor:
        r"""Summed active weights :math:`s(\phi, p, l, x)` of a batch of contexts.

        Args:
            context: ``B x C`` context features (0/1).

        Returns:
            ``B x 2 x 48 x levels``.
        """
        return self._contract(self._active_weights(), context)

    def log_odds(self, context: Tensor) -> Tensor:
        r""":math:`s(\text{true}, p, l, x) - s(\text{false}, p, l, x)`, the log-odds of a true
        correspondence (half the work of :meth:`scores`).

        Args:
            context: ``B x C``.

        Returns:
            ``B x 48 x levels``.
        """
        return self._log_odds(self._active_weights(), context)

    def log_p(self, context: Tensor) -> Tensor:
        r""":math:`\log p(\phi \mid p, l, x)`.

        Args:
            context: ``B x C``.

        Returns:
            ``B x 2 x 48 x levels``; index 1 of dim 1 is :math:`\phi` = true.
        """
        return self.scores(context).log_softmax(dim=1)

    @property
    def discretization(self) -> Discretization:
        """The values of the model's levels: ``spec.levels`` per parameter, uniform over the
        paper's ranges (all a checkpoint's discretization records)."""
        return Discretization(self.spec.levels)

    def context_table(self, morphology, obstacle_height: float,
                      behavior: str = "walk") -> Tensor:
        r""":math:`\log p(\phi = \text{true} \mid p, l, x)` of one validated context, the
        table every query below searches.

        Args:
            morphology: a :class:`~dcgait.robot.Morphology` (its faults are the damage
                features) or its ``6 x 3`` lengths.
            obstacle_height: metres.
            behavior: one of the spec's behaviors.

        Returns:
            ``48 x levels`` float64.
        """
        context = self.spec.context_features(morphology, obstacle_height, behavior)
        with torch.no_grad():
            return self.log_p_true(context.to(self.W.dtype).unsqueeze(0))[0].double()

    def beams(self, morphology, obstacle_height: float, behavior: str = "walk",
              width: int = 8) -> tuple[Tensor, Tensor, Tensor]:
        """The ``width`` most likely CPG parameter sets for one context, exactly, best first
        (:func:`dcgait.search.beam_search` of :meth:`context_table`).

        Returns:
            ``(levels, params, log_likelihood)``: ``width x 48`` long, ``width x 48`` float64
            parameter values (the levels' values), ``width`` (eq. 7, log domain).
        """
        levels, log_likelihood = beam_search(
            self.context_table(morphology, obstacle_height, behavior), width)
        return levels, self.discretization.to_values(levels).double(), log_likelihood

    def candidates(self, morphology, obstacle_height: float, behavior: str = "walk",
                   width: int = 8, n: int = 8, generator: torch.Generator | None = None,
                   ) -> tuple[Tensor, Tensor, Tensor]:
        """:meth:`beams`' ``width`` beams, then ``n - width`` draws from the same
        per-parameter distributions (:func:`dcgait.search.sample`): more varied candidates
        for :func:`dcgait.verify.screen` to judge than the beams, which differ in a few levels.

        Returns:
            ``(levels, params, log_likelihood)`` as :meth:`beams`, ``n`` rows (or the
            ``width`` beams when ``n <= width``), beams first.
        """
        levels, log_likelihood = table_candidates(
            self.context_table(morphology, obstacle_height, behavior), width, n, generator)
        return levels, self.discretization.to_values(levels).double(), log_likelihood

    def rank(self, gaits: Tensor, morphology, obstacle_height: float, behavior: str = "walk",
             n: int = 8, snap: bool = True) -> tuple[Tensor, Tensor]:
        """Whole gaits (``G x 48``, e.g. a library's) ranked for one context: the ``min(n, G')``
        best of the ``G'`` distinct ones and their scores (:func:`dcgait.search.rank_gaits`)."""
        return rank_gaits(self.context_table(morphology, obstacle_height, behavior),
                          self.discretization, gaits, n, snap)

    def refine(self, gaits: Tensor, morphology, obstacle_height: float, behavior: str = "walk",
               n: int = 8, reach: int = 1) -> tuple[Tensor, Tensor]:
        """The ``n`` best of :meth:`rank` (as given), each parameter moved to the level within
        ``reach`` the model prefers for the context (:func:`dcgait.search.refine_gaits`)."""
        return refine_gaits(self.context_table(morphology, obstacle_height, behavior),
                            self.discretization, gaits, n, reach)

    def log_p_true(self, context: Tensor) -> Tensor:
        r""":math:`\log p(\phi = \text{true} \mid p, l, x)`, what beam search maximizes.

        Args:
            context: ``B x C``.

        Returns:
            ``B x 48 x levels``.
        """
        return F.logsigmoid(self.log_odds(context))

    @torch.no_grad()
    def scoring_table(self) -> Tensor:
        r"""The value features folded into the weights' true-minus-false difference.

        Returns:
            ``48 x levels x C`` table :math:`G` with ``log_odds(x) == G @ x`` and
            ``log_p_true(x) == -softplus(-(G @ x))``.
        """
        w = self._active_weights()
        return torch.bmm(self._active_values, w[:, :, 1] - w[:, :, 0])

    def _active_weights(self) -> Tensor:
        """``W[:, v, p, :]`` for the value features ``v`` of each parameter's kind, laid out
        parameter-major so the per-parameter products need no transposes; ``48 x V' x 2 x C``.
        """
        return self.W.permute(2, 1, 0, 3)[self._parameter_index, self._value_index]

    @torch.no_grad()
    def _set_active_weights(self, w: Tensor) -> None:
        self.W.permute(2, 1, 0, 3)[self._parameter_index, self._value_index] = w

    def _log_odds(self, w: Tensor, context: Tensor) -> Tensor:
        """:meth:`log_odds` from active weights ``w`` (``48 x V' x 2 x C``)."""
        return self._contract(w[:, :, 1:] - w[:, :, :1], context)[:, 0]

    def _contract(self, w: Tensor, context: Tensor) -> Tensor:
        """``sum_v sum_c g[p, l, v] w[p, v, k, c] x[b, c]`` for ``w`` ``48 x V' x K x C`` and
        contexts ``B x C``; ``B x K x 48 x levels``."""
        context = context.to(w.dtype)
        g = self._active_values  # 48 x levels x V'
        p, v, k, c = w.shape
        b, levels = context.shape[0], g.shape[1]
        # Contract the smaller side first: context-first costs ~KPV(C + L) per context;
        # folding the value features first costs KPVLC once plus KPLC per context.
        if b * (c + levels) * v < levels * c * (v + b):
            s = torch.bmm(g, (w.reshape(-1, c) @ context.T).reshape(p, v, k * b))
        else:
            s = torch.bmm(g, w.reshape(p, v, k * c)).reshape(-1, c) @ context.T
        return s.reshape(p, levels, k, b).permute(3, 2, 0, 1)

    def scorer(self) -> Scorer:
        """A :class:`Scorer` of the current weights (a snapshot; retraining does not move it)."""
        return Scorer(self.scoring_table())

    def weight_norms(self) -> dict[str, float]:
        """L2 norms of ``W`` by feature group: ``value_<kind>`` over the value features of a
        kind, ``context_<group>`` over each group of :meth:`FeatureSpec.context_groups`, and
        ``all``."""
        with torch.no_grad():
            kinds = self.spec.value_feature_kinds()
            norms = {f"value_{k}": self.W[:, [i for i, kk in enumerate(kinds) if kk == k]]
                     .norm().item() for k in KINDS}
            norms.update({f"context_{name}": self.W[..., idx].norm().item()
                          for name, idx in self.spec.context_groups().items() if idx})
            norms["all"] = self.W.norm().item()
        return norms

    def factor_weights(self) -> dict[str, Tensor]:
        """The weights of the factors of each parameter kind: ``W[:, v, p, :]`` for value
        features ``v`` and parameters ``p`` of that kind (the rest never become active)."""
        kinds = self.spec.value_feature_kinds()
        params = param_kinds()
        out = {}
        for i, kind in enumerate(KINDS):
            v = [j for j, k in enumerate(kinds) if k == kind]
            p = [j for j, k in enumerate(params) if k == i]
            out[kind] = self.W.detach()[:, v][:, :, p].flatten()
        return out


class Scorer(torch.nn.Module):
    r"""Fast, scriptable :math:`\log p(\phi = \text{true} \mid p, l, x)` from a folded table.

    Args:
        table: ``48 x levels x C``, :meth:`FactorGraph.scoring_table`.
    """

    def __init__(self, table: Tensor) -> None:
        super().__init__()
        self.register_buffer("table", table.detach().clone())

    def forward(self, context: Tensor) -> Tensor:
        """Args:
            context: ``B x C`` context features.

        Returns:
            ``B x 48 x levels`` log-probabilities of a true correspondence.
        """
        p, levels, c = self.table.shape
        logit = context.to(self.table.dtype) @ self.table.reshape(p * levels, c).T
        return F.logsigmoid(logit).reshape(context.shape[0], p, levels)


def save_checkpoint(path: str | Path, model: FactorGraph, provenance: dict) -> Path:
    """Write ``{state_dict, spec, discretization, provenance}`` atomically (temp + rename).

    Args:
        provenance: plain data (dicts, lists, strings, numbers), e.g. the config as
            ``OmegaConf.to_container``, seed, git revision, date.
    """
    try:
        json.dumps(provenance)
    except TypeError as e:
        raise ValueError(f"checkpoint provenance must be plain data (dict/list/str/number): "
                         f"{e}") from None
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    payload = {"format": CHECKPOINT_FORMAT, "version": CHECKPOINT_VERSION,
               "state_dict": model.state_dict(), "spec": model.spec.to_dict(),
               "discretization": model.discretization.to_dict(), "provenance": provenance}
    return atomic_write(path, lambda f: torch.save(payload, f))


def read_payload(path: Path, noun: str, fmt: str, version: int, what: str,
                 retrain: str) -> dict:
    """A dcgait model file's payload (``torch.load(weights_only=True)``), refused in one
    line (:class:`CheckpointError`, ``<noun> <path>: ...``) when it is missing, not a torch
    file, not of format ``fmt`` (``what`` names it) or of another version."""
    if not path.is_file():
        raise CheckpointError(f"{noun} {path}: no such file ({retrain})")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # torch raises many types for foreign files; all mean "not ours"
        raise CheckpointError(f"{noun} {path}: not a readable torch checkpoint "
                              f"({type(e).__name__}); {retrain}") from None
    if not isinstance(payload, dict) or payload.get("format") != fmt:
        raise CheckpointError(f"{noun} {path}: not a dcgait {what}")
    if payload.get("version") != version:
        raise CheckpointError(f"{noun} {path}: version {payload.get('version')!r} is not "
                              f"{version}; {retrain}")
    return payload


def load_checkpoint(path: str | Path, spec: FeatureSpec | None = None,
                    ) -> tuple[FactorGraph, dict]:
    """Read a :func:`save_checkpoint` file (``torch.load(weights_only=True)``).

    Args:
        path: the checkpoint.
        spec: if given, the features the caller's config expects; a checkpoint trained with
            other features is an error.

    Returns:
        ``(model, provenance)``; the model in the stored dtype, its levels
        :attr:`FactorGraph.discretization`.

    Raises:
        CheckpointError: one line, when the file is missing or not a dcgait checkpoint, or
            its features or weights do not match this code or ``spec``.
    """
    path = Path(path)
    retrain = "retrain with dcgait train"
    payload = read_payload(path, "checkpoint", CHECKPOINT_FORMAT, CHECKPOINT_VERSION,
                           "factor-graph checkpoint", retrain)
    try:
        stored = FeatureSpec.from_dict(payload["spec"])
        discretization = Discretization.from_dict(payload["discretization"])
    except (KeyError, ValueError) as e:
        raise CheckpointError(f"checkpoint {path}: {e}; {retrain}") from None
    if spec is not None and stored != spec:
        raise CheckpointError(f"checkpoint {path}: trained with {stored}, the config asks for "
                              f"{spec} (features differ); {retrain}")
    if discretization.levels != stored.levels:
        raise CheckpointError(f"checkpoint {path}: discretization has {discretization.levels} "
                              f"levels, its features {stored.levels}; {retrain}")
    state = payload.get("state_dict")
    w = state.get("W") if isinstance(state, dict) else None
    if not isinstance(w, Tensor) or tuple(w.shape) != stored.counts:
        shape = tuple(w.shape) if isinstance(w, Tensor) else None
        raise CheckpointError(f"checkpoint {path}: weights W have shape {shape}, its features "
                              f"{stored.counts}; {retrain}")
    model = FactorGraph(stored, dtype=w.dtype)
    if set(state) != set(model.state_dict()):
        raise CheckpointError(f"checkpoint {path}: state dict keys {sorted(state)} are not "
                              f"{sorted(model.state_dict())}; {retrain}")
    if not torch.equal(state["value_features"], model.value_features):
        raise CheckpointError(f"checkpoint {path}: its value-feature table differs from what "
                              f"this code computes for its features; {retrain}")
    model.load_state_dict(state)
    return model, payload.get("provenance", {})
