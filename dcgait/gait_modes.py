r"""A factor graph whose beams are whole gaits: a mixture of DCGs over the library's gaits.

The paper's factor graph scores every parameter's level on its own (eq. 7). Where a context
holds two different GA gaits, its argmax takes each level from whichever gait dominates it
(or from an edge level no gait chose) and the beams are one incoherent gait eight times. This
model adds the variable that keeps a gait coherent, a gait mode :math:`m`, one per library
gait :math:`g_m` (its levels :math:`\lambda_m` on the grid), and scores a mode and the 48
levels jointly:

.. math::

    s(m, l \mid x) = \underbrace{U_m^\top h(x) + b_m}_{\text{context factor over modes}}
        \; + \; \sum_{p=1}^{48} \psi_p(l_p, m), \qquad
    \psi_p(l, m) = -\kappa\, |l - \lambda_{m, p}|,

    p(m, l \mid x) = e^{s(m, l \mid x)} / Z(x), \qquad
    p(m \mid x) \propto e^{U_m^\top h(x) + b_m} \prod_p \textstyle\sum_{l} e^{\psi_p(l, m)}.

:math:`h(x)` are the paper's boolean context features (:class:`~dcgait.features.FeatureSpec`)
and the per-parameter factors :math:`\psi_p` are log-linear in the distance to the mode's
level (spread :math:`\kappa`). A mode's most likely gait is its own (:math:`\psi = 0`), and it
is decoded to the library gait's *exact* values, off the grid: a parameter on its mode's level
takes the mode's value, any other the level's. So the grid costs a mode nothing.

Beam search is exact over modes x levels: the per-mode tables do not depend on the context,
so each mode's ``width`` best level vectors (:func:`dcgait.search.beam_search`) are found once;
a query adds the context factor and keeps the ``width`` best of the ``M x width``.

Training treats each example's mode as observed. Every context of the library is a softmax
target over its own gaits, weighted by their library rewards (temperature ``temperature``):
the better gait of a context is its first beam. The loss is the cross-entropy of
:math:`p(m \mid x)` with an L2 penalty on :math:`U`; full-batch Adam, seeded (bit-identical on
CPU), logged to TensorBoard. Generalization to an unseen context is the context factor's:
a mode scores by the features its own context shares with the query. With ``similarity``
:math:`\sigma > 0` the context factor also holds a fixed part,
:math:`-\sigma\, \lVert h(x) - h(x_m) \rVert_1` (retrieval's distance to the mode's own
context :math:`x_m`), which for 0/1 features is linear in :math:`h(x)` and so folds into
:math:`U_m, b_m`; the penalty and the training move only the rest.
"""

from __future__ import annotations

import json
import time
from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path

import torch
from torch import Tensor

from ._checks import is_count, is_number
from ._io import atomic_write
from .cpg import NUM_PARAMS
from .factor_graph import CheckpointError, read_payload
from .features import Discretization, FeatureSpec
from .library import BehaviorLibrary, Example, load_libraries
from .search import beam_search

__all__ = ["GaitModes", "ModesConfig", "fit_modes", "is_modes_file", "load_modes",
           "mixture_beams", "save_modes"]

FORMAT = "dcgait.gait_modes"
VERSION = 1


@dataclass(frozen=True)
class ModesConfig:
    """Training of :class:`GaitModes` (``conf/model/modes.yaml``).

    Attributes:
        spread: :math:`\\kappa`, the per-parameter factors' cost per level away from the mode.
        temperature: of the reward-weighted target over a context's gaits (reward units).
        similarity: the weight of a shared factor, minus the Hamming distance between the
            query's context features and the mode's own context's (retrieval's distance);
            0 leaves the generalization to the learned weights alone.
        l2: penalty on the learned part of the context weights ``U`` (summed squares / 2).
        lr: Adam's step.
        epochs: full-batch steps.
        seed: torch's seed before training (full-batch Adam from zero draws nothing, so the
            weights do not depend on it; the model's provenance records it).
    """

    spread: float = 10.0
    temperature: float = 0.05
    similarity: float = 0.0
    l2: float = 0.001
    lr: float = 0.05
    epochs: int = 400
    seed: int = 0

    def __post_init__(self) -> None:
        for name, positive in (("spread", True), ("temperature", True), ("lr", True),
                               ("similarity", False), ("l2", False)):
            if not is_number(getattr(self, name), positive):
                raise ValueError(f"model.{name}={getattr(self, name)!r}: need a finite number "
                                 f"{'>' if positive else '>='} 0")
        for name, least in (("epochs", 1), ("seed", 0)):
            if not is_count(getattr(self, name), least):
                raise ValueError(f"model.{name}={getattr(self, name)!r}: need an integer >= "
                                 f"{least}")

    @classmethod
    def from_mapping(cls, cfg) -> ModesConfig:
        """From the ``model`` config group (its ``kind`` aside); an unknown key is one line."""
        known = {f.name for f in fields(cls)}
        given = {k: v for k, v in dict(cfg).items() if k != "kind"}
        unknown = sorted(set(given) - known)
        if unknown:
            raise ValueError(f"model: unknown key(s) {unknown}; the gait-mode model's keys are "
                             f"{sorted(known)}")
        return cls(**given)


class GaitModes(torch.nn.Module):
    """Gait modes (the library's gaits), a log-linear factor of the context over them, and
    per-parameter factors around each mode's levels.

    Args:
        spec: the context features ``h(x)`` (``C`` of them) and the levels.
        gaits: ``M x 48`` float64, the modes' gaits (exact values).
        ids: the ``M`` gaits' names (e.g. the library's example ids).
        spread: :math:`\\kappa`.

    Attributes:
        U: ``M x C`` context weights; b: ``M`` biases.
        gaits: ``M x 48`` float64 buffer; mode_levels: ``M x 48`` long, the gaits' levels.
    """

    def __init__(self, spec: FeatureSpec, gaits: Tensor, ids: list[str],
                 spread: float = 10.0) -> None:
        super().__init__()
        if gaits.ndim != 2 or gaits.shape[1] != NUM_PARAMS or gaits.shape[0] != len(ids):
            raise ValueError(f"gaits: shape {tuple(gaits.shape)}, expected {len(ids)} x "
                             f"{NUM_PARAMS} (one row per id)")
        self.spec, self.ids, self.spread = spec, list(ids), float(spread)
        modes, c = gaits.shape[0], spec.counts[3]
        self.U = torch.nn.Parameter(torch.zeros(modes, c, dtype=torch.float64))
        self.b = torch.nn.Parameter(torch.zeros(modes, dtype=torch.float64))
        self.register_buffer("gaits", gaits.detach().to(torch.float64).clone())
        self.register_buffer("mode_levels", self.discretization.to_levels(self.gaits))
        self._beams: dict[int, tuple[Tensor, Tensor]] = {}

    @property
    def discretization(self) -> Discretization:
        """The levels' values (uniform over the paper's ranges)."""
        return Discretization(self.spec.levels)

    def extra_repr(self) -> str:
        return f"modes={len(self.ids)}, spread={self.spread}, {self.spec!r}"

    def level_factors(self) -> Tensor:
        """:math:`\\psi_p(l, m)`, ``M x 48 x levels``: 0 on the mode's level."""
        levels = torch.arange(self.spec.levels, dtype=torch.float64)
        return -self.spread * (levels - self.mode_levels.unsqueeze(-1).double()).abs()

    def log_normalizers(self) -> Tensor:
        """:math:`\\log \\prod_p \\sum_l e^{\\psi_p(l, m)}`, ``M``."""
        return self.level_factors().logsumexp(-1).sum(-1)

    def mode_scores(self, context: Tensor) -> Tensor:
        """:math:`U_m^\\top h(x) + b_m`, ``B x M`` for contexts ``B x C``."""
        return context.to(torch.float64) @ self.U.T + self.b

    def mode_log_p(self, context: Tensor) -> Tensor:
        """:math:`\\log p(m \\mid x)`, ``B x M``."""
        return (self.mode_scores(context) + self.log_normalizers()).log_softmax(-1)

    def mode_beams(self, width: int) -> tuple[Tensor, Tensor]:
        """Each mode's ``width`` best level vectors under :math:`\\psi` alone (cached):
        ``M x R x 48`` levels and ``M x R`` scores, ``R = min(width, levels^48)``."""
        if width not in self._beams:
            with torch.no_grad():
                self._beams[width] = beam_search(self.level_factors(), width)
        return self._beams[width]

    def decode(self, modes: Tensor, levels: Tensor) -> Tensor:
        """Parameter values of ``levels`` (``R x 48``) under ``modes`` (``R``): a mode's own
        exact value where a parameter is on its mode's level, the level's value elsewhere."""
        own = levels == self.mode_levels[modes]
        return torch.where(own, self.gaits[modes], self.discretization.to_values(levels).double())

    def query(self, context: Tensor, width: int = 8) -> tuple[Tensor, Tensor, Tensor]:
        """The ``width`` most likely (mode, levels) of one context ``C``, exactly, best first.

        Returns:
            ``(modes, levels, log_p)``: ``R``, ``R x 48``, ``R`` (log p(m, l | x)).
        """
        with torch.no_grad():
            scores = self.mode_scores(context.unsqueeze(0))[0]
            modes, levels, total = mixture_beams(scores, *self.mode_beams(width), width)
            return modes, levels, total - (scores + self.log_normalizers()).logsumexp(0)

    def origin(self, levels: Tensor, params: Tensor) -> dict:
        """Which mode a proposal (``48`` levels and values) comes from: ``{"mode": id,
        "exact": whether it is that library gait itself}``, the mode nearest in levels."""
        nearest = int((self.mode_levels != levels).sum(1).argmin())
        return {"mode": self.ids[nearest], "exact": bool(torch.equal(params,
                                                                     self.gaits[nearest]))}

    def beams(self, morphology, obstacle_height: float, behavior: str = "walk",
              width: int = 8) -> tuple[Tensor, Tensor, Tensor]:
        """As :meth:`dcgait.factor_graph.FactorGraph.beams`: ``(levels, params,
        log_likelihood)``, ``width`` rows, best first, each a mode's gait or a variant."""
        context = self.spec.context_features(morphology, obstacle_height, behavior)
        modes, levels, log_p = self.query(context, width)
        return levels, self.decode(modes, levels), log_p

    def candidates(self, morphology, obstacle_height: float, behavior: str = "walk",
                   width: int = 8, n: int = 8, generator: torch.Generator | None = None,
                   ) -> tuple[Tensor, Tensor, Tensor]:
        """:meth:`beams`, then ``n - width`` draws of a mode from :math:`p(m \\mid x)` and of
        each level from its mode's factor (as :meth:`FactorGraph.candidates`)."""
        context = self.spec.context_features(morphology, obstacle_height, behavior)
        modes, levels, log_p = self.query(context, width)
        if n > len(levels):
            with torch.no_grad():
                scores = self.mode_scores(context.unsqueeze(0))[0]
                log_z = (scores + self.log_normalizers()).logsumexp(0)
                mode_p = (scores + self.log_normalizers() - log_z).exp()
                drawn = torch.multinomial(mode_p, n - len(levels), replacement=True,
                                          generator=generator)
                factors = self.level_factors()[drawn]  # D x 48 x levels
                picked = torch.multinomial(factors.softmax(-1).flatten(0, 1), 1,
                                           generator=generator).view(len(drawn), NUM_PARAMS)
                psi = factors.gather(2, picked.unsqueeze(-1)).squeeze(-1).sum(-1)
                draw_log_p = scores[drawn] + psi - log_z
            modes, levels = torch.cat([modes, drawn]), torch.cat([levels, picked])
            log_p = torch.cat([log_p, draw_log_p])
        return levels, self.decode(modes, levels), log_p


def mixture_beams(mode_scores: Tensor, beam_levels: Tensor, beam_scores: Tensor, width: int,
                  ) -> tuple[Tensor, Tensor, Tensor]:
    """The ``width`` best (mode, levels) of a mixture, from each mode's own best level vectors.

    The global best ``width`` lie within the modes' best ``width`` each (a mode adds the same
    score to all of its level vectors), so the merge is exact.

    Args:
        mode_scores: ``M``; beam_levels: ``M x R x P``; beam_scores: ``M x R``, best first.

    Returns:
        ``(modes, levels, scores)``: ``K``, ``K x P``, ``K`` with ``K = min(width, M R)``;
        equal scores keep the lower mode first.
    """
    r = beam_scores.shape[1]
    total = (mode_scores.unsqueeze(1) + beam_scores).flatten()
    # a stable sort, so that ties are broken by mode and then by each mode's own order
    order = torch.sort(total, descending=True, stable=True).indices[:width]
    modes = order // r
    return modes, beam_levels[modes, order % r], total[order]


def _targets(examples: list[Example], own: Tensor, temperature: float,
             ) -> tuple[Tensor, Tensor]:
    """One row per distinct context of the examples' contexts ``own`` (``M x C``): its
    features (``K x C``) and the reward-weighted target over the ``M`` modes (``K x M``, each
    row a distribution over that context's gaits)."""
    contexts: dict[tuple, list[int]] = {}
    for i, row in enumerate(own.tolist()):
        contexts.setdefault(tuple(row), []).append(i)
    x = torch.tensor(list(contexts), dtype=torch.float64)
    target = torch.zeros(len(contexts), len(examples), dtype=torch.float64)
    for k, members in enumerate(contexts.values()):
        rewards = torch.tensor([examples[i].reward for i in members], dtype=torch.float64)
        target[k, members] = (rewards / temperature).softmax(0)
    return x, target


def fit_modes(library: BehaviorLibrary | list[Example], spec: FeatureSpec,
              cfg: ModesConfig = ModesConfig(), log_dir: str | Path | None = None,
              ) -> GaitModes:
    """Train :class:`GaitModes` on a library (one mode per example; module docstring).

    Args:
        library: its examples are the modes and the training contexts.
        spec: the context features.
        log_dir: if given, TensorBoard scalars ``modes/loss``, ``modes/top1`` (the share of
            contexts whose most likely mode is their best-rewarded gait).
    """
    examples = list(library)
    if not examples:
        raise ValueError("library: no examples to train the gait modes on")
    model = GaitModes(spec, torch.stack([ex.params_tensor() for ex in examples]),
                      [ex.id for ex in examples], cfg.spread)
    own = torch.stack([spec.example_context(ex) for ex in examples])
    x, target = _targets(examples, own, cfg.temperature)
    best = target.argmax(1)
    writer = None
    if log_dir is not None:
        from torch.utils.tensorboard import SummaryWriter
        writer = SummaryWriter(str(log_dir))
    # The similarity factor -similarity * (Hamming distance of x to the mode's own context)
    # is linear in x for 0/1 features, so it folds into fixed parts of U and b; the L2
    # penalty and the training move only what the library adds to it.
    fixed_u, fixed_b = 2 * cfg.similarity * own, -cfg.similarity * own.sum(1)
    torch.manual_seed(cfg.seed)
    optimizer = torch.optim.Adam([model.U, model.b], lr=cfg.lr)
    log_norm = model.log_normalizers().detach()
    for epoch in range(cfg.epochs):
        optimizer.zero_grad()
        scores = x @ (model.U + fixed_u).T + model.b + fixed_b
        log_p = (scores + log_norm).log_softmax(-1)
        nll = -(target * log_p).sum(1).mean()
        loss = nll + 0.5 * cfg.l2 * model.U.pow(2).sum()
        loss.backward()
        optimizer.step()
        if writer is not None and (epoch % 20 == 0 or epoch == cfg.epochs - 1):
            writer.add_scalar("modes/loss", float(loss.detach()), epoch)
            writer.add_scalar("modes/nll", float(nll.detach()), epoch)
            writer.add_scalar("modes/top1", float((log_p.argmax(1) == best).double().mean()),
                              epoch)
    if writer is not None:
        writer.close()
    with torch.no_grad():
        model.U.add_(fixed_u)
        model.b.add_(fixed_b)
    model.config = cfg
    model.fit_metrics = {"loss": float(loss.detach()), "nll": float(nll.detach()),
                         "top1": float((log_p.argmax(1) == best).double().mean())}
    return model


def train_from_config(config: Mapping, out: str | Path) -> tuple[Path, dict]:
    """``dcgait train model=modes``: :func:`fit_modes` on the config's libraries and
    features (seed ``seed``), written as ``out/modes.pt`` with TensorBoard events in
    ``out/tensorboard``; as :func:`dcgait.training.train_from_config`."""
    from .training import library_paths, training_record

    spec = FeatureSpec.from_dict(config["features"])
    paths = library_paths(config)
    library = load_libraries(paths)
    cfg = replace(ModesConfig.from_mapping(config["model"]), seed=config["seed"])
    start = time.perf_counter()
    model = fit_modes(library, spec, cfg, log_dir=Path(out) / "tensorboard")
    metrics = {"modes": len(model.ids), "seconds": time.perf_counter() - start,
               **model.fit_metrics}
    return save_modes(Path(out) / "modes.pt", model,
                      training_record(config, library, paths, metrics)), metrics


def save_modes(path: str | Path, model: GaitModes, provenance: dict) -> Path:
    """Write the model atomically: weights, modes, features, spread and provenance."""
    json.dumps(provenance)
    payload = {"format": FORMAT, "version": VERSION, "U": model.U.detach().clone(),
               "b": model.b.detach().clone(), "gaits": model.gaits.clone(),
               "ids": list(model.ids), "spread": model.spread, "spec": model.spec.to_dict(),
               "config": asdict(getattr(model, "config", ModesConfig(spread=model.spread))),
               "provenance": provenance}
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    return atomic_write(path, lambda f: torch.save(payload, f))


def is_modes_file(path: str | Path) -> bool:
    """Whether ``path`` holds a :func:`save_modes` file (not a factor-graph checkpoint)."""
    try:  # mapped: the format is read without reading a factor graph's 25 MB of weights
        payload = torch.load(path, map_location="cpu", weights_only=True, mmap=True)
    except Exception:  # not ours in some way; the factor graph's loader says which
        return False
    return isinstance(payload, dict) and payload.get("format") == FORMAT


def load_modes(path: str | Path, spec: FeatureSpec | None = None) -> tuple[GaitModes, dict]:
    """Read a :func:`save_modes` file (``weights_only``): ``(model, provenance)``.

    Args:
        spec: if given, the features the caller's config expects.

    Raises:
        CheckpointError: one line naming the file and what is wrong with it.
    """
    path = Path(path)
    retrain = "retrain with dcgait train model=modes"
    payload = read_payload(path, "gait-modes model", FORMAT, VERSION, "gait-modes file",
                           retrain)
    try:
        stored = FeatureSpec.from_dict(payload["spec"])
        model = GaitModes(stored, payload["gaits"], payload["ids"], payload["spread"])
        model.U.data.copy_(payload["U"])
        model.b.data.copy_(payload["b"])
        model.config = ModesConfig(**payload["config"])
    except (KeyError, ValueError, TypeError, RuntimeError) as e:
        raise CheckpointError(f"gait-modes model {path}: {e}; {retrain}") from None
    if spec is not None and stored != spec:
        raise CheckpointError(f"gait-modes model {path}: trained with {stored}, the config "
                              f"asks for {spec} (features differ); {retrain}")
    return model, payload.get("provenance", {})
