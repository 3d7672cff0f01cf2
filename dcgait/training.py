r"""Training the factor graph on a library's labelled correspondences (:class:`LabelledSet`).

Training maximizes the labelled correspondences' likelihood with an L2 penalty, as h2sl,
divided by the total row weight :math:`N` so that the learning rate does not depend on the
size of the library (h2sl's :math:`\lambda` on its summed objective is :math:`\lambda N`
here); :math:`w_r` counts merged duplicate examples and :math:`\omega_y` weights the classes:

.. math::

    \mathcal{L}(W) = \frac{1}{N} \sum_r w_r\, \omega_{y_r}\, (-\log p(\phi = y_r \mid p_r,
    l_r, x_r)) + \frac{\lambda}{2} \lVert W \rVert^2 .
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path

import torch
import torch.nn.functional as F
from torch import Tensor

from .cpg import NUM_PARAMS
from .factor_graph import FactorGraph, save_checkpoint
from .features import Discretization, FeatureSpec
from .labelled import LabelledSet
from .library import BehaviorLibrary, load_libraries
from .provenance import file_sha256, provenance

__all__ = ["NEWTON_MAX_ROWS", "LabelledSet", "TrainConfig", "library_paths",
           "nearest_level_accuracy", "train", "train_from_config"]

log = logging.getLogger("dcgait.train")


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
                                 f"(see dcgait.training.TrainConfig)")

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


def library_paths(config: Mapping) -> list[Path]:
    """A ``dcgait train`` config's library files: ``library.path``, then ``extra_libraries``."""
    return [Path(p) for p in (config["library"]["path"], *(config.get("extra_libraries") or ()))]


def train_from_config(config: Mapping, out: str | Path) -> tuple[Path, dict]:
    """Train the factor graph a ``dcgait train`` config describes and write ``out/model.pt``.

    Args:
        config: the resolved config (``OmegaConf.to_container(cfg, resolve=True)``); its
            ``features``, ``train``, libraries (:func:`library_paths`) and ``seed`` are read,
            and all of it is the checkpoint's provenance beside the libraries' digests.
        out: the folder of ``model.pt`` and of the TensorBoard events (``tensorboard/``).

    Returns:
        The checkpoint's path and :func:`train`'s metrics.
    """
    train_cfg = TrainConfig.from_mapping(config["train"])
    spec = FeatureSpec.from_dict(config["features"])
    paths = library_paths(config)
    library = load_libraries(paths)
    data = LabelledSet.from_library(library, spec, Discretization(spec.levels))
    log.info(f"{len(library)} examples -> {len(data):,} labelled correspondences, {spec}")
    model, metrics = train(FactorGraph(spec), data, train_cfg,
                           log_dir=Path(out) / "tensorboard", seed=config["seed"])
    return save_checkpoint(Path(out) / "model.pt", model,
                           training_record(config, library, paths, metrics)), metrics


def training_record(config: Mapping, library: BehaviorLibrary, paths: list[Path],
                    metrics: dict) -> dict:
    """A trained model's provenance: the config, its seed and git revision, the libraries it
    learned from with their digests (what :func:`dcgait.registry.stale` checks), metrics."""
    return provenance(config, config["seed"], library=str(paths[0].resolve()),
                      library_provenance=library.provenance, metrics=metrics,
                      extra_libraries=[str(p.resolve()) for p in paths[1:]],
                      library_sha256={str(p.resolve()): file_sha256(p) for p in paths})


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
