"""Priors: what a gait is expected to earn on the new robot before any trial.

A prior proposes a finite set of gaits and, for each, the kernel's features, a predicted
reward and an uncertainty (:class:`Candidates`). The loop (:class:`dcgait.adapt.Adaptation`)
models a trial's reward as

.. math::  y(x) = m(x) + r(x) + \\varepsilon,\\qquad
           r \\sim \\mathcal{GP}\\big(0,\\; u(x)\\,u(x')\\,k(x, x')\\big),

with :math:`m` the prior's predicted reward, :math:`u` its uncertainty and :math:`k` a
Matérn 5/2 kernel over the prior's features (with the prior's length scale), so every prior
plugs into the same Gaussian process. Three are shipped:

* :class:`ITEPrior` — Intelligent Trial and Error (Cully et al., 2015): a map of diverse
  gaits, each with its simulated reward on the intact robot; the features are the six duty
  factors, the length scale 0.4.
* :class:`RetrievalPrior` — the library gaits of the contexts nearest to the robot, with
  their library rewards; the features are the normalized parameters.
* :class:`LearnedPrior` — any reward model of (gait, context) (:class:`RewardModel`) over a
  candidate set; :class:`KernelRewardModel` is a first one, a GP fitted on the library's
  and the map's rewards.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import torch
from torch import Tensor

from ..baselines import nearest_examples
from ..cpg import NUM_PARAMS, param_bounds, validate_params
from ..library import BehaviorLibrary
from ..robot import Morphology
from ..sim import MAX_OBSTACLE_HEIGHT

__all__ = ["Candidates", "DamagePrior", "ITEPrior", "KernelRewardModel", "LearnedPrior", "Prior",
           "RetrievalPrior", "RewardModel", "StridePrior", "UnloadedPrior", "context_vector",
           "library_observations", "normalize_params"]

#: The smallest uncertainty a prior may state: a zero would make a candidate's reward
#: certain, and no trial could then move it.
MIN_SD = 1e-3


def normalize_params(params: Tensor) -> Tensor:
    """Parameters (``... x 48``) mapped to the unit cube of :func:`dcgait.cpg.param_bounds`."""
    lo, hi = param_bounds(params.dtype)
    return (params - lo) / (hi - lo)


@dataclass(frozen=True)
class Candidates:
    """A prior's gaits.

    Attributes:
        params: ``C x 48`` CPG parameters.
        features: ``C x d`` the kernel's inputs.
        mean: ``C`` predicted reward (eq. 4).
        sd: ``C`` uncertainty of that prediction (reward units, > 0).
        labels: ``C`` names, e.g. ``map 17`` or ``library normal_h0.000_s1``.
    """

    params: Tensor
    features: Tensor
    mean: Tensor
    sd: Tensor
    labels: tuple[str, ...]

    def __post_init__(self) -> None:
        c = self.params.shape[0]
        if self.params.dim() != 2 or self.params.shape[1] != NUM_PARAMS or c == 0:
            raise ValueError(f"candidates: params must be C x 48 with C >= 1, got "
                             f"{tuple(self.params.shape)}")
        validate_params(self.params)
        for name in ("features", "mean", "sd"):
            value = getattr(self, name)
            if value.shape[0] != c or not bool(torch.isfinite(value).all()):
                raise ValueError(f"candidates: {name} must have {c} finite rows, got shape "
                                 f"{tuple(value.shape)}")
        if self.features.dim() != 2 or self.mean.dim() != 1 or self.sd.dim() != 1:
            raise ValueError("candidates: features must be C x d, mean and sd C")
        if bool((self.sd <= 0).any()):
            raise ValueError("candidates: sd must be positive")
        if len(self.labels) != c:
            raise ValueError(f"candidates: {len(self.labels)} labels for {c} gaits")

    def __len__(self) -> int:
        return self.params.shape[0]


class Prior:
    """The interface of a prior (subclasses set :attr:`source` and :attr:`lengthscale`).

    Attributes:
        source: what its candidates are called in a trial's record (``map``, ``library``...).
        lengthscale: the Matérn 5/2 length scale over its features.
    """

    source = "prior"
    lengthscale = 0.4

    def candidates(self) -> Candidates:
        """The prior's gaits, features, predicted rewards and uncertainties."""
        raise NotImplementedError

    def describe(self, params: Tensor, descriptor: Tensor | None = None,
                 ) -> tuple[Tensor, float, float]:
        """Features (``d``), predicted reward and uncertainty of a gait the prior did not
        propose (e.g. one a user tried): those of the candidate nearest to it in normalized
        parameter space."""
        c = self.candidates()
        distance = (normalize_params(c.params) - normalize_params(params.to(c.params))).norm(dim=1)
        i = int(distance.argmin())
        return c.features[i], float(c.mean[i]), float(c.sd[i])


def _check_rewards(rewards: Tensor, n: int, where: str) -> Tensor:
    rewards = torch.as_tensor(rewards, dtype=torch.float64)
    if rewards.shape != (n,) or not bool(torch.isfinite(rewards).all()):
        raise ValueError(f"{where}: rewards must be {n} finite numbers, got shape "
                         f"{tuple(rewards.shape)}")
    return rewards


def _spread(rewards: Tensor) -> float:
    """The rewards' standard deviation (one reward: 0.3, the rollouts' own noise)."""
    return max(float(rewards.std()), MIN_SD) if len(rewards) > 1 else 0.3


class ITEPrior(Prior):
    """Intelligent Trial and Error's prior: a map of gaits with simulated rewards.

    Each gait's features are its six duty factors (legs LF..RB, in [0, 1]) on the intact
    robot, its predicted reward its simulated reward there, and the kernel IT&E's Matérn 5/2
    with length scale 0.4. IT&E states no uncertainty per gait: every gait gets the same,
    by default the spread of the map's rewards (a damaged robot may lose about as much as the
    map's gaits differ by).

    Args:
        params: ``N x 48`` the map's gaits (a MAP-Elites repertoire's elites, or any set).
        descriptors: ``N x 6`` their duty factors.
        rewards: ``N`` their simulated rewards.
        sd: the uncertainty of every prediction (``None``: the rewards' standard deviation).
        lengthscale: of the kernel over the descriptor.
    """

    source = "map"

    def __init__(self, params: Tensor, descriptors: Tensor, rewards: Tensor,
                 sd: float | None = None, lengthscale: float = 0.4) -> None:
        params = torch.as_tensor(params, dtype=torch.float64)
        n = params.shape[0] if params.dim() == 2 else 0
        descriptors = torch.as_tensor(descriptors, dtype=torch.float64)
        if descriptors.shape != (n, 6) or not bool(
                ((descriptors >= 0) & (descriptors <= 1)).all()):
            raise ValueError(f"map: descriptors must be {n} x 6 duty factors in [0, 1], got "
                             f"shape {tuple(descriptors.shape)}")
        rewards = _check_rewards(rewards, n, "map")
        self.lengthscale = float(lengthscale)
        spread = _spread(rewards) if sd is None else float(sd)
        self._candidates = Candidates(params, descriptors, rewards,
                                      torch.full((n,), max(spread, MIN_SD), dtype=torch.float64),
                                      tuple(f"map {i}" for i in range(n)))

    def candidates(self) -> Candidates:
        return self._candidates

    def describe(self, params, descriptor=None):
        """With a measured ``descriptor`` the gait sits at it, with the prediction of the
        nearest map gait in descriptor space (IT&E's cell); without, as :class:`Prior`."""
        if descriptor is None:
            return super().describe(params)
        c = self._candidates
        descriptor = torch.as_tensor(descriptor, dtype=c.features.dtype)
        i = int((c.features - descriptor).norm(dim=1).argmin())
        return descriptor, float(c.mean[i]), float(c.sd[i])


class UnloadedPrior(Prior):
    """A map prior told which legs are gone: each gait's prediction is lowered by how much
    it leaned on them on the intact robot,

    .. math::  m'(x) = m(x) - w \\, \\max_x m(x) \\, \\overline{d}_{\\text{lost}}(x),

    :math:`\\overline{d}_{\\text{lost}}` the mean duty factor (map descriptor) of the missing
    legs. A gait that kept a lost leg on the ground half the time stood on it; one that held
    it up walks without it, which is what a map of diverse gaits holds for this loss. The
    features, uncertainties and kernel are the base prior's; ``w = 0`` is the base prior.

    Args:
        base: a prior whose candidates are a map's gaits (:class:`ITEPrior`,
            :class:`LearnedPrior` over a map).
        descriptors: ``C x 6`` those gaits' duty factors on the intact robot.
        missing: per leg (LF..RB), whether it is missing
            (:attr:`dcgait.robot.Morphology.missing_legs`).
        weight: :math:`w` (>= 0).
    """

    def __init__(self, base: Prior, descriptors: Tensor, missing: tuple[bool, ...],
                 weight: float) -> None:
        c = base.candidates()
        descriptors = torch.as_tensor(descriptors, dtype=torch.float64)
        if descriptors.shape != (len(c), 6):
            raise ValueError(f"unloaded prior: descriptors must be {len(c)} x 6, got shape "
                             f"{tuple(descriptors.shape)}")
        if len(missing) != 6 or not any(missing):
            raise ValueError("unloaded prior: missing must flag 6 legs, at least one missing")
        if isinstance(weight, bool) or not weight >= 0:
            raise ValueError(f"unloaded prior: weight={weight!r}: need a number >= 0")
        self.base, self.source, self.lengthscale = base, base.source, base.lengthscale
        load = descriptors[:, torch.tensor(missing)].mean(dim=1)
        self._candidates = Candidates(
            c.params, c.features, c.mean - float(weight) * float(c.mean.max()) * load, c.sd,
            c.labels)

    def candidates(self) -> Candidates:
        return self._candidates

    def describe(self, params, descriptor=None):
        """The base prior's: a gait it did not propose was measured on the damaged robot,
        where a lost leg's duty factor is 0 whatever the gait leaned on before."""
        return self.base.describe(params, descriptor)


class StridePrior(Prior):
    """A prior's gaits with a shorter stride: every leg's horizontal semi-axis :math:`a_i`
    scaled by ``scale``, predictions, uncertainties and features kept.

    A robot that lost a leg stands on a smaller support polygon; a long stride carries its
    centre of mass past the polygon's edge and it tips over. A shorter stride walks slower
    and tips less. The base's ranking is kept: the gaits that walked best stay the first
    tried. Whether it pays is for the adaptation study's validation cells to say.

    Args:
        base: any prior.
        scale: in (0, 1]; 1 is the base prior.
    """

    def __init__(self, base: Prior, scale: float) -> None:
        if isinstance(scale, bool) or not 0 < scale <= 1:
            raise ValueError(f"stride prior: scale={scale!r}: need a number in (0, 1]")
        c = base.candidates()
        params = c.params.clone()
        params[:, 0::8] *= float(scale)
        self.base, self.source, self.lengthscale = base, base.source, base.lengthscale
        self.scale = float(scale)
        self._candidates = Candidates(params, c.features, c.mean, c.sd, tuple(
            f"{label} (stride {scale:g})" for label in c.labels))

    def candidates(self) -> Candidates:
        return self._candidates


class RetrievalPrior(Prior):
    """The library gaits of the nearest contexts, each predicted to earn its library reward.

    The features are the normalized parameters (length scale 1: two library gaits are about
    2 apart, so a trial says little about another gait).

    Args:
        params: ``N x 48`` the gaits.
        rewards: ``N`` their library rewards.
        labels: ``N`` names.
        sd: the uncertainty of every prediction (``None``: the rewards' standard deviation).
    """

    source = "library"
    lengthscale = 1.0

    def __init__(self, params: Tensor, rewards: Tensor, labels: list[str],
                 sd: float | None = None) -> None:
        params = torch.as_tensor(params, dtype=torch.float64)
        rewards = _check_rewards(rewards, params.shape[0], "retrieval")
        spread = _spread(rewards) if sd is None else float(sd)
        self._candidates = Candidates(params, normalize_params(params), rewards,
                                      torch.full_like(rewards, max(spread, MIN_SD)),
                                      tuple(labels))

    @classmethod
    def from_library(cls, library: BehaviorLibrary, spec, robot: Morphology,
                     obstacle_height: float, n: int = 8, behavior: str = "walk",
                     sd: float | None = None) -> RetrievalPrior:
        """The ``n`` gaits of the contexts nearest to ``robot`` at ``obstacle_height`` by
        ``spec``'s context features (:func:`dcgait.baselines.nearest_examples`)."""
        examples = nearest_examples(library, spec, robot, obstacle_height, n, behavior)
        if not examples:
            raise ValueError("retrieval: the library is empty")
        return cls(torch.stack([ex.params_tensor() for ex in examples]),
                   torch.tensor([ex.reward for ex in examples], dtype=torch.float64),
                   [f"library {ex.id}" for ex in examples], sd)

    def candidates(self) -> Candidates:
        return self._candidates


def context_vector(robot: Morphology, obstacle_height: float,
                   dtype: torch.dtype = torch.float64) -> Tensor:
    """What a reward model knows of a context, ``55``: the built link lengths leg by leg
    (``18``, over 0.25 m, so a missing leg's femur and tibia are 0), each joint's torque
    fraction and locked angle (``18 + 18``, :meth:`~dcgait.robot.Morphology.actuation`) and
    the obstacle height over the largest (``1``)."""
    actuation = robot.actuation(dtype)
    return torch.cat([robot.built_lengths(dtype).flatten() / 0.25,
                      actuation[..., 0].flatten(), actuation[..., 1].flatten(),
                      torch.tensor([obstacle_height / MAX_OBSTACLE_HEIGHT], dtype=dtype)])


def library_observations(library: BehaviorLibrary) -> tuple[Tensor, Tensor, Tensor]:
    """Every library gait as an observation of a reward model: ``params`` (``N x 48``),
    ``contexts`` (``N x 55``, :func:`context_vector`) and ``rewards`` (``N``)."""
    return (torch.stack([ex.params_tensor() for ex in library]),
            torch.stack([context_vector(ex.morphology, ex.obstacle_height) for ex in library]),
            torch.tensor([ex.reward for ex in library], dtype=torch.float64))


class RewardModel(Protocol):
    """A model of a gait's reward in a context (what :class:`LearnedPrior` plugs in)."""

    def predict(self, params: Tensor, context: Tensor) -> tuple[Tensor, Tensor]:
        """Mean and standard deviation (each ``C``) of the reward of ``params`` (``C x 48``)
        in ``context`` (one :func:`context_vector`)."""
        ...


class KernelRewardModel:
    """A GP regression of reward on (normalized gait, context), fitted by marginal
    likelihood: the product of a Matérn 5/2 over the gait and one over the context (one
    length scale each), scaled, with a learned noise, on standardized rewards (BoTorch's
    ``SingleTaskGP``).

    Args:
        model: the fitted ``SingleTaskGP`` (use :meth:`fit`).
    """

    def __init__(self, model) -> None:
        self.model = model

    @classmethod
    def fit(cls, params: Tensor, contexts: Tensor, rewards: Tensor, max_points: int = 1500,
            seed: int = 0) -> KernelRewardModel:
        """Fit on ``N`` observations: ``params`` (``N x 48``), ``contexts`` (``N x k``),
        ``rewards`` (``N``); more than ``max_points`` are subsampled (an exact GP is cubic in
        them), keeping the best quarter and drawing the rest at random with ``seed``."""
        from botorch.fit import fit_gpytorch_mll
        from botorch.models import SingleTaskGP
        from botorch.models.transforms import Standardize
        from gpytorch.kernels import MaternKernel, ScaleKernel
        from gpytorch.mlls import ExactMarginalLogLikelihood

        params = torch.as_tensor(params, dtype=torch.float64)
        contexts = torch.as_tensor(contexts, dtype=torch.float64)
        rewards = _check_rewards(rewards, params.shape[0], "reward model")
        if contexts.shape[0] != params.shape[0] or params.shape[0] < 2:
            raise ValueError("reward model: needs at least 2 observations, as many contexts "
                             "as gaits")
        if len(rewards) > max_points:
            best = torch.argsort(rewards, descending=True)[:max_points // 4]
            rest = torch.ones(len(rewards), dtype=torch.bool)
            rest[best] = False
            pool = rest.nonzero().squeeze(1)
            g = torch.Generator().manual_seed(seed)
            drawn = pool[torch.randperm(len(pool), generator=g)[:max_points - len(best)]]
            keep = torch.cat([best, drawn])
            params, contexts, rewards = params[keep], contexts[keep], rewards[keep]
        x = torch.cat([normalize_params(params), contexts], dim=1)
        gait, context = tuple(range(NUM_PARAMS)), tuple(range(NUM_PARAMS, x.shape[1]))
        kernel = ScaleKernel(MaternKernel(nu=2.5, active_dims=gait)
                             * MaternKernel(nu=2.5, active_dims=context))
        model = SingleTaskGP(x, rewards.unsqueeze(1), covar_module=kernel,
                             outcome_transform=Standardize(1))
        fit_gpytorch_mll(ExactMarginalLogLikelihood(model.likelihood, model))
        return cls(model.eval())

    @classmethod
    def offline(cls, library: BehaviorLibrary, gait_map, map_context: Tensor,
                seed: int = 0) -> KernelRewardModel:
        """Fitted on what was learned offline: every library gait in its own context and
        every gait of ``gait_map`` (a :class:`~dcgait.adapt.GaitMap`) in ``map_context``
        (``k``, :func:`context_vector` of the robot and terrain the map was measured on)."""
        params, contexts, rewards = library_observations(library)
        return cls.fit(torch.cat([params, gait_map.params]),
                       torch.cat([contexts, map_context.expand(len(gait_map), -1)]),
                       torch.cat([rewards, gait_map.rewards]), seed=seed)

    def predict(self, params: Tensor, context: Tensor) -> tuple[Tensor, Tensor]:
        params = torch.as_tensor(params, dtype=torch.float64)
        x = torch.cat([normalize_params(params),
                       torch.as_tensor(context, dtype=torch.float64).expand(len(params), -1)],
                      dim=1)
        with torch.no_grad():
            mean, var = [], []
            for chunk in x.split(2048):
                posterior = self.model.posterior(chunk)
                mean.append(posterior.mean.squeeze(-1))
                var.append(posterior.variance.squeeze(-1))
        return torch.cat(mean), torch.cat(var).clamp_min(0).sqrt()


class LearnedPrior(Prior):
    """A reward model's predictions for the new context over a candidate set.

    Args:
        params: ``C x 48`` the candidates (e.g. a map's gaits and the library's).
        features: ``C x d`` the kernel's features for them (e.g. their duty factors on the
            intact robot, with ``lengthscale`` 0.4; or :func:`normalize_params` with 1).
        model: a :class:`RewardModel`.
        context: the new context, :func:`context_vector` of the robot and terrain.
        labels: ``C`` names.
        lengthscale: of the kernel over ``features``.
    """

    source = "learned"

    def __init__(self, params: Tensor, features: Tensor, model: RewardModel, context: Tensor,
                 labels: list[str], lengthscale: float = 0.4) -> None:
        params = torch.as_tensor(params, dtype=torch.float64)
        mean, sd = model.predict(params, context)
        self.lengthscale = float(lengthscale)
        self._candidates = Candidates(params, torch.as_tensor(features, dtype=torch.float64),
                                      mean.to(torch.float64),
                                      sd.to(torch.float64).clamp_min(MIN_SD), tuple(labels))

    @classmethod
    def over_map(cls, gait_map, model: RewardModel, context: Tensor,
                 library: Candidates | None = None) -> LearnedPrior:
        """The model's predictions over the gaits of ``gait_map``, placed by their duty
        factors on the map's robot (length scale 0.4); with ``library`` (e.g. the candidates
        of a :class:`RetrievalPrior`), over the map's gaits and those, all placed by their
        normalized parameters with retrieval's length scale, since a library gait has no duty
        factors measured on the map's robot."""
        if library is None:
            return cls(gait_map.params, gait_map.descriptors, model, context,
                       list(gait_map.labels))
        params = torch.cat([gait_map.params.to(torch.float64), library.params])
        return cls(params, normalize_params(params), model, context,
                   [*gait_map.labels, *library.labels], lengthscale=RetrievalPrior.lengthscale)

    def candidates(self) -> Candidates:
        return self._candidates


#: Legs by position along the body (LF..RB order): front, middle, back.
_POSITIONS = ((0, 3), (1, 4), (2, 5))


def _damage_features(others: Tensor, same: Tensor, shared: Tensor, load: Tensor,
                     build: Tensor, missing: Tensor) -> Tensor:
    """``N x 9`` regression inputs of one damage for ``N`` gaits (see :class:`DamagePrior`)."""
    n = len(build)
    where = torch.tensor([float(missing[list(legs)].sum()) / 2 for legs in _POSITIONS],
                         dtype=torch.float64)
    return torch.cat([torch.stack([others, same, shared, load, build], dim=1),
                      torch.full((n, 1), float(missing.sum()) / 2, dtype=torch.float64),
                      where.expand(n, 3)], dim=1)


class DamagePrior(Prior):
    """A map's gaits on a damaged robot, predicted from how they walked under other damages
    (:class:`~dcgait.adapt.DamageRollouts`).

    For gait :math:`i` and damage :math:`c` the inputs are the gait's mean reward over the
    other damages measured, over those that lose as many legs and over those that lose one
    of the same legs, the mean duty factor it gave the lost legs on the intact robot (a gait
    that held a leg up walks without it), its simulated reward on the intact robot, the
    number of lost legs and where they sit (front, middle, back). A GP (BoTorch's
    ``SingleTaskGP``, ARD kernel, normalized inputs, standardized rewards) is fitted on every
    measured (gait, damage) whose damage the prior may use, each row's "other damages" means
    leaving its own damage out, so no row sees its own reward; its prediction for the robot's
    damage, with the GP's noise (what it cannot explain), is each gait's mean and
    uncertainty. The loop's kernel is IT&E's, over the
    intact duty factors.

    Args:
        gait_map: the intact robot's map.
        data: rollouts of that map's gaits on damaged robots.
        missing: per leg (LF..RB), whether the robot lost it.
        exclude: conditions the prior may not learn from: for a held-out claim, the damage
            in question and its mirror image (:func:`~dcgait.adapt.mirror_condition`).
        max_points: at most this many rows (drawn with ``seed``; an exact GP is cubic in
            them).
    """

    source = "damage"

    def __init__(self, gait_map, data, missing: tuple[bool, ...], exclude=(),
                 max_points: int = 600, seed: int = 0) -> None:
        from botorch.fit import fit_gpytorch_mll
        from botorch.models import SingleTaskGP
        from botorch.models.transforms import Normalize, Standardize
        from gpytorch.mlls import ExactMarginalLogLikelihood

        data.check_map(gait_map)
        if len(missing) != 6:
            raise ValueError("damage prior: missing must flag 6 legs")
        train = [k for k, c in enumerate(data.conditions) if c not in set(exclude)]
        if len(train) < 2:
            raise ValueError(f"damage prior: {len(train)} damages left to learn from after "
                             f"excluding {list(exclude)}; need 2")
        rewards, lost = data.rewards[train], data.missing[train]
        duty, build = gait_map.descriptors[data.gaits], gait_map.rewards[data.gaits]
        n_lost = lost.sum(1)

        def load(mask: Tensor) -> Tensor:
            return (duty * mask).sum(1) / max(float(mask.sum()), 1.0)

        def means(mask: Tensor, rest: list[int]) -> tuple[Tensor, Tensor, Tensor]:
            alike = [u for u in rest if n_lost[u] == int(mask.sum())] or rest
            shared = [u for u in rest if bool((lost[u] & mask).any())] or alike
            return rewards[rest].mean(0), rewards[alike].mean(0), rewards[shared].mean(0)

        rows, targets = [], []
        for t in range(len(train)):
            rest = [u for u in range(len(train)) if u != t]
            rows.append(_damage_features(*means(lost[t], rest), load(lost[t].to(duty)), build,
                                         lost[t]))
            targets.append(rewards[t])
        x, y = torch.cat(rows), torch.cat(targets)
        if len(y) > max_points:
            keep = torch.randperm(len(y), generator=torch.Generator().manual_seed(seed))
            x, y = x[keep[:max_points]], y[keep[:max_points]]
        model = SingleTaskGP(x, y.unsqueeze(1), input_transform=Normalize(x.shape[1]),
                             outcome_transform=Standardize(1))
        fit_gpytorch_mll(ExactMarginalLogLikelihood(model.likelihood, model))
        target = torch.tensor(missing, dtype=torch.bool)
        features = _damage_features(*means(target, list(range(len(train)))),
                                    load(target.to(duty)), build, target)
        with torch.no_grad():
            posterior = model.eval().posterior(features, observation_noise=True)
        self.exclude = tuple(exclude)
        self._candidates = Candidates(
            data.params, duty, posterior.mean.detach().squeeze(-1).to(torch.float64),
            posterior.variance.detach().squeeze(-1).clamp_min(0).sqrt().to(torch.float64)
            .clamp_min(MIN_SD), tuple(gait_map.labels[i] for i in data.gaits.tolist()))

    def candidates(self) -> Candidates:
        return self._candidates
