r"""The factor graph over CPG parameters: log-linear factors, training and checkpoints.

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

Training maximizes the labelled correspondences' likelihood with an L2 penalty, as h2sl,
divided by the total row weight :math:`N` so that the learning rate does not depend on the
size of the library (h2sl's :math:`\lambda` on its summed objective is :math:`\lambda N`
here); :math:`w_r` counts merged duplicate examples and :math:`\omega_y` weights the classes:

.. math::

    \mathcal{L}(W) = \frac{1}{N} \sum_r w_r\, \omega_{y_r}\, (-\log p(\phi = y_r \mid p_r,
    l_r, x_r)) + \frac{\lambda}{2} \lVert W \rVert^2 .
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path

import torch
import torch.nn.functional as F
from torch import Tensor

from ._io import atomic_write
from .cpg import NUM_PARAMS, param_kinds
from .features import KINDS, Discretization, FeatureSpec, LabelledSet, retrieve
from .library import BehaviorLibrary, Example
from .search import infer_beams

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

    def beams(self, morphology, obstacle_height: float, behavior: str = "walk",
              width: int = 8) -> tuple[Tensor, Tensor, Tensor]:
        """The ``width`` most likely CPG parameter sets for one context, exactly, best first.

        Args:
            morphology: a :class:`~dcgait.robot.Morphology` (or its ``6 x 3`` lengths).
            obstacle_height: metres.
            behavior: one of the spec's behaviors.

        Returns:
            ``(levels, params, log_likelihood)``: ``width x 48`` long, ``width x 48`` float64
            values, ``width`` (:func:`dcgait.search.infer_beams`).
        """
        return infer_beams(self, self.spec, self.discretization, morphology, obstacle_height,
                           behavior, width)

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


@dataclass(frozen=True)
class TrainConfig:
    """Settings of :func:`train` (``conf/train/default.yaml``).

    Attributes:
        optimizer: ``newton`` (Newton's method in the span of the data, to the optimum of
            the convex objective; libraries of up to :data:`NEWTON_MAX_ROWS` contexts x levels),
            ``lbfgs`` (full batch, strong-Wolfe line search: the optimum too, slower), ``adam``
            or ``sgd`` (with Nesterov momentum ``momentum``).
        lr: learning rate (``lbfgs``: the initial step, 1 for a quasi-Newton step).
        momentum: SGD momentum (ignored by Adam).
        batch_size: rows per minibatch; 0 = all rows. Rows stay grouped by context (contexts
            are shuffled, not rows), so a minibatch scores only the few contexts it holds.
        epochs: maximum passes over the rows.
        l2: :math:`\\lambda` of the penalty :math:`\\frac{\\lambda}{2}\\lVert W\\rVert^2` on
            the mean objective (module docstring).
        context_l2: the penalty of the weights on context features other than the behavior's
            (what makes a factor depend on robot and terrain) in place of ``l2``; ``None``:
            ``l2``. Above ``l2`` it shrinks the model toward one that ignores the context —
            per behavior, a fit of the library's level frequencies — so that a context is
            trusted only as far as the examples support it.
        true_class_weight: :math:`\\omega_1`, the weight of the rare true rows (1 of 21) relative
            to false rows.
        tol: ``adam``/``sgd``: converged when the epoch loss changes by less than ``tol``
            relative to the previous epoch's, ``patience`` epochs in a row (Adam's early
            overshoot can make one flat epoch on the way).
        patience: see ``tol``.
        grad_tol: ``newton``, ``lbfgs``: converged when the objective's gradient has an L2
            norm below this; the objective is strongly convex, so its value is then within
            ``grad_tol**2 / l2`` of the optimum (``metrics["gap_bound"]``).
        dtype: ``float32`` or ``float64`` of the weights while training.
        log_every: epochs between TensorBoard scalars (and the accuracy evaluation).
        histogram_every: epochs between weight histograms.
    """

    optimizer: str = "adam"
    lr: float = 0.005
    momentum: float = 0.9
    batch_size: int = 0
    epochs: int = 1000
    l2: float = 1e-4
    context_l2: float | None = None
    true_class_weight: float = 1.0
    tol: float = 1e-4
    patience: int = 3
    grad_tol: float = 1e-6
    dtype: str = "float32"
    log_every: int = 10
    histogram_every: int = 25

    def __post_init__(self) -> None:
        checks = {
            "optimizer": self.optimizer in ("newton", "lbfgs", "adam", "sgd"),
            "lr": self.lr > 0, "momentum": 0 <= self.momentum < 1,
            "batch_size": isinstance(self.batch_size, int) and self.batch_size >= 0,
            "epochs": isinstance(self.epochs, int) and self.epochs >= 1,
            "l2": self.l2 >= 0, "true_class_weight": self.true_class_weight > 0,
            "context_l2": self.context_l2 is None or self.context_l2 > 0,
            "tol": self.tol >= 0, "grad_tol": self.grad_tol > 0,
            "patience": isinstance(self.patience, int) and self.patience >= 1,
            "dtype": self.dtype in ("float32", "float64"),
            "log_every": self.log_every >= 1, "histogram_every": self.histogram_every >= 1,
        }
        for key, ok in checks.items():
            if not ok:
                raise ValueError(f"train.{key}={getattr(self, key)!r} is not valid "
                                 f"(see dcgait.factor_graph.TrainConfig)")

    @classmethod
    def from_mapping(cls, cfg: TrainConfig | Mapping | None) -> TrainConfig:
        """From a dict or ``DictConfig``; unknown keys are an error."""
        if cfg is None or isinstance(cfg, TrainConfig):
            return cfg or cls()
        known = {f.name for f in fields(cls)}
        unknown = set(cfg) - known
        if unknown:
            raise ValueError(f"train: unknown setting(s) {sorted(unknown)}; known: "
                             f"{sorted(known)}")
        return cls(**{k: cfg[k] for k in cfg})


def train(model: FactorGraph, labelled_set: LabelledSet,
          cfg: TrainConfig | Mapping | None = None, log_dir: str | Path | None = None,
          seed: int = 0) -> tuple[FactorGraph, dict]:
    """Fit the factor weights to a labelled set by minibatch gradient descent.

    Stops at ``cfg.epochs`` or once converged (``cfg.tol``, ``cfg.patience``). Deterministic on
    CPU for a given seed and thread count (minibatch order comes from a seeded generator).
    The work is many small ops: on a busy machine ``torch.set_num_threads(1)`` can be several
    times faster than more threads (``scripts/bench_train.py --threads``).

    Args:
        model: the factor graph to train in place (cast to ``cfg.dtype``).
        labelled_set: encoded with the same feature spec as ``model``.
        cfg: :class:`TrainConfig` or a mapping of its fields.
        log_dir: TensorBoard directory; scalars ``train/loss``,
            ``train/nearest_level_accuracy``, ``weights/norm_<group>``, histograms
            ``factor/<kind>`` and the hparams. ``None`` writes nothing.
        seed: of the minibatch order.

    Returns:
        ``(model, metrics)`` with metrics ``loss`` (last epoch's objective),
        ``nearest_level_accuracy``, ``epochs``, ``converged`` and ``seconds``.
    """
    cfg = TrainConfig.from_mapping(cfg)
    if model.spec != labelled_set.spec:
        raise ValueError(f"train: the labelled set was encoded with {labelled_set.spec}, the "
                         f"model has {model.spec}")
    if cfg.context_l2 is not None and cfg.context_l2 != cfg.l2:
        if cfg.l2 <= 0:
            raise ValueError("train.context_l2 needs train.l2 > 0 (it scales the context "
                             "features by sqrt(l2 / context_l2))")
        # A penalty l2 on weights of features scaled by s is a penalty l2 / s^2 on the
        # weights of the features themselves: train on scaled contexts, then fold s back.
        scale = torch.full((labelled_set.contexts.shape[1],), math.sqrt(cfg.l2 / cfg.context_l2),
                           dtype=torch.float64)
        scale[model.spec.context_groups()["behavior"]] = 1.0
        model, metrics = _fit(model, replace(labelled_set,
                                             contexts=labelled_set.contexts * scale),
                              cfg, log_dir, seed)
        with torch.no_grad():
            model.W.mul_(scale.to(model.W.dtype))
        return model, metrics
    return _fit(model, labelled_set, cfg, log_dir, seed)


def _fit(model: FactorGraph, labelled_set: LabelledSet, cfg: TrainConfig,
         log_dir: str | Path | None, seed: int) -> tuple[FactorGraph, dict]:
    """:func:`train` on contexts as given (``cfg.context_l2`` already folded into them)."""
    dtype = getattr(torch, cfg.dtype)
    model.to(dtype)
    data = _TrainingData(labelled_set, cfg.true_class_weight, dtype)
    generator = torch.Generator().manual_seed(seed)
    # Only W's active third (FactorGraph) ever gets a gradient; the rest is zero from
    # initialisation and L2 keeps it there. Optimizing that third alone spares each step a
    # gather, a fresh full-size gradient (page faults on 9 MB) and 2/3 of the optimizer's work.
    active = torch.nn.Parameter(model._active_weights().detach().clone())
    writer = _writer(log_dir)
    if cfg.optimizer == "lbfgs":
        return _train_lbfgs(model, labelled_set, cfg, data, active, writer, seed)
    if cfg.optimizer == "newton":
        return _train_newton(model, labelled_set, cfg, data, writer, seed)
    # weight_decay adds l2 * W to the gradient: the penalty's gradient, without autograd.
    if cfg.optimizer == "adam":
        optimizer = torch.optim.Adam([active], lr=cfg.lr, weight_decay=cfg.l2, fused=True)
    else:
        optimizer = torch.optim.SGD([active], lr=cfg.lr, momentum=cfg.momentum,
                                    nesterov=cfg.momentum > 0, weight_decay=cfg.l2)
    start = time.perf_counter()
    previous, flat, converged = math.inf, 0, False
    for epoch in range(1, cfg.epochs + 1):
        nll = 0.0
        for rows in data.minibatches(cfg.batch_size, generator):
            optimizer.zero_grad(set_to_none=True)
            batch_nll, batch_weight = data.nll(model, active, rows)
            batch_nll.backward()
            optimizer.step()
            nll += batch_nll.item() * batch_weight / data.total_weight
        w = active.detach().flatten()
        loss = nll + 0.5 * cfg.l2 * torch.dot(w, w).item()
        flat = flat + 1 if abs(previous - loss) <= cfg.tol * previous < math.inf else 0
        converged = flat >= cfg.patience
        last = converged or epoch == cfg.epochs
        if last or writer is not None and (epoch % cfg.log_every == 0
                                           or epoch % cfg.histogram_every == 0):
            model._set_active_weights(active)
        if writer is not None and (epoch % cfg.log_every == 0 or last):
            _log_scalars(writer, model, epoch, loss, nll,
                         nearest_level_accuracy(model, labelled_set))
        if writer is not None and (epoch % cfg.histogram_every == 0 or last):
            for kind, w in model.factor_weights().items():
                writer.add_histogram(f"factor/{kind}", w, epoch)
        previous = loss
        if converged:
            break
    seconds = time.perf_counter() - start
    metrics = {"loss": loss, "nearest_level_accuracy": nearest_level_accuracy(model,
               labelled_set), "epochs": epoch, "converged": converged, "seconds": seconds}
    _close(writer, cfg, seed, metrics)
    return model, metrics


def _train_lbfgs(model: FactorGraph, labelled_set: LabelledSet, cfg: TrainConfig,
                 data: _TrainingData, active: torch.nn.Parameter, writer, seed: int,
                 ) -> tuple[FactorGraph, dict]:
    """Full-batch L-BFGS on the whole objective (mean NLL + L2), ``log_every`` iterations per
    call so that TensorBoard sees the descent; stops at ``epochs`` iterations or when the
    gradient's norm is below ``grad_tol`` (the gradient test).

    The likelihood sees only ``d = W[true] - W[false]``, and for a given ``d`` the penalty is
    least at ``W = (-d/2, d/2)``, so the optimum is found over ``d`` alone (half the
    variables) with the penalty ``(l2/4) ||d||^2``; it is ``l2/2``-strongly convex, which
    bounds the gap to the optimum by ``||grad||^2 / l2``.
    """
    rows = torch.arange(len(data.label))
    half = torch.nn.Parameter((active[:, :, 1:] - active[:, :, :1]).detach().clone())
    optimizer = torch.optim.LBFGS([half], lr=cfg.lr, max_iter=cfg.log_every, history_size=10,
                                  tolerance_grad=0.0, tolerance_change=0.0,
                                  line_search_fn="strong_wolfe")

    def weights(d: Tensor) -> Tensor:
        return torch.cat([-0.5 * d, 0.5 * d], dim=2)

    def objective() -> Tensor:
        optimizer.zero_grad(set_to_none=True)
        nll, _ = data.nll(model, weights(half), rows)
        d = half.flatten()
        loss = nll + 0.25 * cfg.l2 * torch.dot(d, d)
        loss.backward()
        return loss

    start = time.perf_counter()
    iterations, converged, loss, grad_norm = 0, False, math.inf, math.inf
    while iterations < cfg.epochs:
        before = optimizer.state[half].get("n_iter", 0)
        optimizer.step(objective)
        after = optimizer.state[half].get("n_iter", 0)
        iterations += max(1, after - before)
        loss = float(objective().detach())
        grad_norm = float(half.grad.norm())
        converged = grad_norm <= cfg.grad_tol
        stalled = after == before  # the line search found no decrease: at float precision
        if writer is not None:
            model._set_active_weights(weights(half.detach()))
            nll = loss - 0.25 * cfg.l2 * float(half.detach().square().sum())
            _log_scalars(writer, model, iterations, loss, nll,
                         nearest_level_accuracy(model, labelled_set))
            writer.add_scalar("train/gradient_norm", grad_norm, iterations)
        if converged or stalled:
            break
    model._set_active_weights(weights(half.detach()))
    return _at_optimum(model, labelled_set, cfg, writer, seed, loss, iterations, converged,
                       grad_norm, time.perf_counter() - start)


def _at_optimum(model: FactorGraph, labelled_set: LabelledSet, cfg: TrainConfig, writer,
                seed: int, loss: float, iterations: int, converged: bool, grad_norm: float,
                seconds: float) -> tuple[FactorGraph, dict]:
    """The closing histograms, hparams and metrics of the gradient-tested trainers."""
    if writer is not None:
        for kind, w in model.factor_weights().items():
            writer.add_histogram(f"factor/{kind}", w, iterations)
    metrics = {"loss": loss, "nearest_level_accuracy": nearest_level_accuracy(model,
               labelled_set), "epochs": iterations, "converged": converged,
               "seconds": seconds, "gradient_norm": grad_norm,
               "gap_bound": grad_norm ** 2 / cfg.l2 if cfg.l2 > 0 else math.inf}
    _close(writer, cfg, seed, metrics)
    return model, metrics


#: the most (distinct context x level) rows per parameter ``newton`` solves for: it holds
#: 48 such square systems in float64 (48 x 1,500^2 x 8 B = 860 MB)
NEWTON_MAX_ROWS = 1500


def _train_newton(model: FactorGraph, labelled_set: LabelledSet, cfg: TrainConfig,
                  data: _TrainingData, writer, seed: int) -> tuple[FactorGraph, dict]:
    """Newton's method on the objective over ``d = W[true] - W[false]`` (see
    :func:`_train_lbfgs`), in float64, all 48 parameters at once.

    Per parameter the margins are linear in ``d[p]`` (``V' x C``) through the product
    features ``g[p, l] (x) x_i`` of a row's level and context, and the penalty is
    ``(l2/4) ||d||^2``, so the optimum lies in the span of the rows' features (the
    representer theorem): ``d[p] = sum_{i,l} alpha[p, i, l] g[p, l] (x) x_i`` with one
    ``alpha`` per distinct (context, level) — 19 x 21 = 399 numbers per parameter for the
    paper's library instead of 60 x 132. The Gram matrix of the product features is the
    elementwise product of the level and context Gram matrices, and the Newton system
    ``(D K + l2/2 I) delta = r`` is ``n x n``; a backtracking (Armijo) step per parameter keeps
    every step a descent. Converged when the gradient's L2 norm (``sqrt(r' K r)``) is below
    ``grad_tol``, which bounds the gap to the optimum by ``grad_tol**2 / l2``.
    """
    if cfg.l2 <= 0:
        raise ValueError("train.optimizer=newton needs train.l2 > 0 (the objective is then "
                         "strongly convex); use lbfgs or adam for l2 = 0")
    f64 = torch.float64
    x = data.contexts.to(f64)  # E x C
    g = model._active_values.to(f64)  # 48 x L x V'
    contexts, levels = x.shape[0], g.shape[1]
    n = contexts * levels
    if n > NEWTON_MAX_ROWS:
        raise ValueError(f"train.optimizer=newton: {contexts} contexts x {levels} levels = "
                         f"{n} rows per parameter, more than the {NEWTON_MAX_ROWS} it solves "
                         f"for; use train.optimizer=lbfgs for a library this large")
    # true and false weight of every (parameter, context, level), over the objective's total
    index = (data.parameter * contexts + data.context) * levels + data.level
    weight = data.row_weight.to(f64) / data.total_weight
    zeros = torch.zeros(NUM_PARAMS * n, dtype=f64)
    w_true = zeros.index_add(0, index, weight * (data.label == 1)).reshape(NUM_PARAMS, n)
    w_false = zeros.index_add(0, index, weight * (data.label == 0)).reshape(NUM_PARAMS, n)
    gram = (torch.bmm(g, g.transpose(1, 2))[:, None, :, None, :]
            * (x @ x.T)[None, :, None, :, None]).reshape(NUM_PARAMS, n, n)
    mu = 0.5 * cfg.l2

    def objective(alpha: Tensor, margin: Tensor) -> Tensor:
        """Per parameter: weighted NLL + (l2/4) ||d[p]||^2, ``48``."""
        return ((w_true * F.softplus(-margin) + w_false * F.softplus(margin)).sum(1)
                + 0.5 * mu * (alpha * margin).sum(1))

    start = time.perf_counter()
    alpha = torch.zeros(NUM_PARAMS, n, dtype=f64)
    margin = torch.zeros(NUM_PARAMS, n, dtype=f64)
    value = objective(alpha, margin)
    iterations, converged, grad_norm = 0, False, math.inf
    while True:
        p_true = torch.sigmoid(margin)
        r = w_false * p_true - w_true * (1 - p_true) + mu * alpha
        kr = torch.bmm(gram, r[:, :, None])[:, :, 0]
        grad_norm = float((r * kr).sum().clamp_min(0).sqrt())
        if writer is not None:
            _log_newton(writer, model, labelled_set, alpha, g, x, float(value.sum()), mu,
                        iterations, grad_norm)
        converged = grad_norm <= cfg.grad_tol
        if converged or iterations >= cfg.epochs:
            break
        system = gram * ((w_true + w_false) * p_true * (1 - p_true))[:, :, None]
        system.diagonal(dim1=1, dim2=2).add_(mu)
        delta = torch.linalg.solve(system, r)
        step_margin = torch.bmm(gram, delta[:, :, None])[:, :, 0]
        slope = (r * step_margin).sum(1)  # -(directional derivative) along -delta
        t = torch.ones(NUM_PARAMS, dtype=f64)
        for _ in range(40):
            trial = objective(alpha - t[:, None] * delta, margin - t[:, None] * step_margin)
            ok = (trial <= value - 1e-4 * t * slope) | (slope <= 0)
            if bool(ok.all()):
                break
            t = torch.where(ok, t, 0.5 * t)
        alpha = alpha - t[:, None] * delta
        margin = margin - t[:, None] * step_margin
        value = objective(alpha, margin)
        iterations += 1
    _set_from_span(model, alpha, g, x)
    return _at_optimum(model, labelled_set, cfg, writer, seed, float(value.sum()), iterations,
                       converged, grad_norm, time.perf_counter() - start)


def _set_from_span(model: FactorGraph, alpha: Tensor, g: Tensor, x: Tensor) -> Tensor:
    """Set the model's weights from span coefficients ``alpha`` (``48 x E*L``) of the value
    features ``g`` (``48 x L x V'``) and contexts ``x`` (``E x C``); returns ``d``."""
    d = torch.einsum("pil,plv,ic->pvc", alpha.reshape(NUM_PARAMS, x.shape[0], g.shape[1]), g, x)
    model._set_active_weights(torch.stack([-0.5 * d, 0.5 * d], dim=2).to(model.W.dtype))
    return d


def _log_newton(writer, model: FactorGraph, labelled_set: LabelledSet, alpha: Tensor,
                g: Tensor, x: Tensor, loss: float, mu: float, iteration: int,
                grad_norm: float) -> None:
    """TensorBoard scalars of one Newton iteration (the weights set from ``alpha``)."""
    d = _set_from_span(model, alpha, g, x)
    nll = loss - 0.5 * mu * float(d.square().sum())
    _log_scalars(writer, model, iteration, loss, nll,
                 nearest_level_accuracy(model, labelled_set))
    writer.add_scalar("train/gradient_norm", grad_norm, iteration)


def _close(writer, cfg: TrainConfig, seed: int, metrics: dict) -> None:
    if writer is None:
        return
    hparams = {k: v for k, v in asdict(cfg).items() if v is not None} | {"seed": seed}
    writer.add_hparams(hparams, {"hparam/loss": metrics["loss"], "hparam/nearest_level_accuracy":
                                 metrics["nearest_level_accuracy"]}, run_name=".")
    writer.close()


class _TrainingData:
    """The labelled rows as tensors of the training dtype, with per-context row ranges."""

    def __init__(self, labelled_set: LabelledSet, true_class_weight: float,
                 dtype: torch.dtype) -> None:
        self.contexts = labelled_set.contexts.to(dtype)
        self.context, self.parameter = labelled_set.context, labelled_set.parameter
        self.level, self.label = labelled_set.level, labelled_set.label
        # -log p(phi = y) = softplus(sign * (s_true - s_false)), sign = -1 for y = true.
        self.sign = (1 - 2 * self.label).to(dtype)
        class_weight = torch.where(self.label == 1, true_class_weight, 1.0)
        self.row_weight = (labelled_set.weight * class_weight).to(dtype)
        self.total_weight = self.row_weight.sum().item()
        # Rows are sorted by context (LabelledSet), so each context owns one slice.
        counts = torch.bincount(self.context, minlength=len(self.contexts))
        self.bounds = torch.cat([torch.zeros(1, dtype=torch.long), counts.cumsum(0)])

    def minibatches(self, batch_size: int, generator: torch.Generator):
        """Row-index tensors, contexts in a random order, ``batch_size`` rows each."""
        order = torch.randperm(len(self.contexts), generator=generator)
        rows = torch.cat([torch.arange(self.bounds[c], self.bounds[c + 1]) for c in order])
        yield from rows.split(batch_size or len(rows))

    def nll(self, model: FactorGraph, active: Tensor, rows: Tensor) -> tuple[Tensor, float]:
        """Weighted mean negative log-likelihood of some rows under the active weights, and
        the rows' total weight."""
        # Minibatches hold runs of rows per context (minibatches()), so no sort is needed.
        present, where = torch.unique_consecutive(self.context[rows], return_inverse=True)
        margin = model._log_odds(active, self.contexts[present])
        if margin.requires_grad:
            margin.register_hook(_flush_subnormal)
        nll = F.softplus(self.sign[rows] * margin[where, self.parameter[rows], self.level[rows]])
        weight = self.row_weight[rows]
        total = weight.sum()
        return (weight * nll).sum() / total, total.item()


def _flush_subnormal(grad: Tensor) -> Tensor:
    """Zero the gradients of rows the model is already sure of (|grad| ~ e^-90, subnormal):
    subnormal operands make the backward matrix products several times slower on CPU."""
    return grad.masked_fill(grad.abs() < torch.finfo(grad.dtype).tiny, 0.0)


@torch.no_grad()
def nearest_level_accuracy(model: FactorGraph, labelled_set: LabelledSet) -> float:
    """Fraction of (example, parameter) whose most likely level is the labelled one,
    weighted by how many library examples each merged example stands for."""
    log_p = model.log_p_true(labelled_set.contexts.to(model.W.dtype))
    best = log_p[labelled_set.example_context].argmax(dim=-1)
    hits = (best == labelled_set.example_levels).to(torch.float64).mean(dim=1)
    weight = labelled_set.example_weight
    return float((hits * weight).sum() / weight.sum())


def marginal_table(library: BehaviorLibrary | list[Example],
                   discretization: Discretization) -> Tensor:
    """The context-free model: each parameter's level frequencies in the library (add-one
    smoothed), as a ``48 x L`` log-probability table for :func:`dcgait.search.beam_search`;
    its argmax (ties: the lowest level) is every parameter's most common level."""
    levels = discretization.to_levels(torch.stack([ex.params_tensor() for ex in library]))
    counts = torch.stack([torch.bincount(levels[:, j], minlength=discretization.levels)
                          for j in range(levels.shape[1])]).double() + 1.0
    return (counts / counts.sum(dim=1, keepdim=True)).log()


def context_key(example: Example) -> tuple:
    """What the model sees of an example: behavior, robot (lengths and faults) and height."""
    robot = {k: v for k, v in example.morphology.to_dict().items() if k != "name"}
    return example.behavior, json.dumps(robot, sort_keys=True), round(example.obstacle_height, 9)


def split_contexts(library: BehaviorLibrary | list[Example], seed: int = 0,
                   ) -> tuple[list[tuple], list[tuple]]:
    """The library's contexts (:func:`context_key`) in two seeded halves: *validation*
    contexts, on which every design is chosen (the regularization, the proposer), and *test*
    contexts, looked at once with the chosen design. Validation gets the larger half; each
    half keeps library order."""
    keys = list(dict.fromkeys(context_key(e) for e in library))
    order = torch.randperm(len(keys), generator=torch.Generator().manual_seed(seed)).tolist()
    chosen = set(order[:(len(keys) + 1) // 2])
    return ([k for i, k in enumerate(keys) if i in chosen],
            [k for i, k in enumerate(keys) if i not in chosen])


def leave_one_out(library: BehaviorLibrary | list[Example], spec: FeatureSpec,
                  discretization: Discretization, cfg: TrainConfig | Mapping | None = None,
                  seed: int = 0, by: str = "example", contexts: list[tuple] | None = None,
                  ) -> dict:
    """Hold out each example (or each context with all its examples), train on the rest and
    score the held-out gaits' nearest levels — beside the context-free predictor that
    answers every parameter's most common level among the training examples (ties: the
    lowest level), which a model must beat to have learned anything from the context, and
    retrieval, which answers the nearest training context's gait
    (:func:`dcgait.features.retrieve`).

    Args:
        by: ``"example"`` (one GA run out at a time) or ``"context"`` (every example of
            the same behavior, robot and height out at once, :func:`context_key`).
        contexts: hold out only the examples of these contexts (e.g. one half of
            :func:`split_contexts`); the rest of the library always trains.

    Returns:
        ``accuracy``, ``context_free`` and ``retrieval`` (mean held-out nearest-level
        accuracies) and ``per_example`` (``{id: (model, context-free, retrieval)}``).
    """
    if by not in ("example", "context"):
        raise ValueError(f"leave_one_out: by={by!r}, choose 'example' or 'context'")
    examples = list(library.examples if isinstance(library, BehaviorLibrary) else library)
    key = (lambda e: e.id) if by == "example" else context_key
    groups = list(dict.fromkeys(key(e) for e in examples if contexts is None
                                or context_key(e) in contexts))
    if len(dict.fromkeys(key(e) for e in examples)) < 2:
        raise ValueError(f"leave_one_out: needs at least two {by}s")
    if not groups:
        raise ValueError("leave_one_out: none of the given contexts is in the library")
    per_example = {}
    for group in groups:
        held_out = [e for e in examples if key(e) == group]
        rest = [e for e in examples if key(e) != group]
        model, _ = train(FactorGraph(spec), LabelledSet.from_library(rest, spec, discretization),
                         cfg, seed=seed)
        common = marginal_table(rest, discretization).argmax(dim=1)
        first = held_out[0]
        nearest = discretization.to_levels(retrieve(rest, spec, first.morphology,
                                                    first.obstacle_height, 1, first.behavior)[0])
        for example in held_out:
            test = LabelledSet.from_library([example], spec, discretization)
            truth = discretization.to_levels(example.params_tensor())
            per_example[example.id] = (nearest_level_accuracy(model, test),
                                       float((truth == common).double().mean()),
                                       float((truth == nearest).double().mean()))
    n = len(per_example)
    return {"accuracy": sum(m for m, _, _ in per_example.values()) / n,
            "context_free": sum(c for _, c, _ in per_example.values()) / n,
            "retrieval": sum(r for _, _, r in per_example.values()) / n,
            "per_example": per_example}


def save_checkpoint(path: str | Path, model: FactorGraph, discretization: Discretization,
                    provenance: dict) -> Path:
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
               "discretization": discretization.to_dict(), "provenance": provenance}
    return atomic_write(path, lambda f: torch.save(payload, f))


def load_checkpoint(path: str | Path, spec: FeatureSpec | None = None,
                    ) -> tuple[FactorGraph, Discretization, dict]:
    """Read a :func:`save_checkpoint` file (``torch.load(weights_only=True)``).

    Args:
        path: the checkpoint.
        spec: if given, the features the caller's config expects; a checkpoint trained with
            other features is an error.

    Returns:
        ``(model, discretization, provenance)``; the model in the stored dtype.

    Raises:
        CheckpointError: one line, when the file is missing or not a dcgait checkpoint, or
            its features or weights do not match this code or ``spec``.
    """
    path = Path(path)
    retrain = "retrain with dcgait train"
    if not path.is_file():
        raise CheckpointError(f"checkpoint {path}: no such file ({retrain})")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # torch raises many types for foreign files; all mean "not ours"
        raise CheckpointError(f"checkpoint {path}: not a readable torch checkpoint "
                              f"({type(e).__name__}); {retrain}") from None
    if not isinstance(payload, dict) or payload.get("format") != CHECKPOINT_FORMAT:
        raise CheckpointError(f"checkpoint {path}: not a dcgait factor-graph checkpoint")
    if payload.get("version") != CHECKPOINT_VERSION:
        raise CheckpointError(f"checkpoint {path}: version {payload.get('version')!r} is not "
                              f"{CHECKPOINT_VERSION}; {retrain}")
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
    provenance = payload.get("provenance", {})
    return model, discretization, provenance


def _writer(log_dir: str | Path | None):
    if log_dir is None:
        return None
    from torch.utils.tensorboard import SummaryWriter

    return SummaryWriter(log_dir=str(log_dir))


def _log_scalars(writer, model: FactorGraph, epoch: int, loss: float, nll: float,
                 accuracy: float) -> None:
    writer.add_scalar("train/loss", loss, epoch)
    writer.add_scalar("train/nll", nll, epoch)
    writer.add_scalar("train/nearest_level_accuracy", accuracy, epoch)
    for name, norm in model.weight_norms().items():
        writer.add_scalar(f"weights/norm_{name}", norm, epoch)
