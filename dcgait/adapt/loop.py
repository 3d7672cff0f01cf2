"""The ask/tell loop: Bayesian optimization of one robot's gait over a prior's candidates.

Each trial's reward is modelled as the prior's prediction plus a Gaussian-process residual
(:mod:`dcgait.adapt.priors`) plus rollout noise of a known standard deviation. The GP is
BoTorch's ``SingleTaskGP`` with the prior's prediction as its mean and the covariance

.. math::  u(x)\\,u(x')\\,\\big[k_{5/2}(f, f'; \\ell) + w\\,k_{5/2}(z, z'; \\ell_z)\\big],

:math:`f` the prior's features (IT&E: the six duty factors, :math:`\\ell = 0.4`), :math:`z`
the normalized 48 parameters and :math:`u` the prior's uncertainty. The second term is what
lets the loop leave the prior's set: around the recommended gait, Gaussian perturbations of
its parameters (clipped to :func:`dcgait.cpg.param_bounds`) join the candidates with its
features and prediction; only their parameters tell them apart, and a trial of one tells the
GP about its neighbours within :math:`\\ell_z`. With :math:`w = 0` (no perturbations) the
model is IT&E's, with our rollout noise instead of its 0.001.

The hyperparameters are fixed, as IT&E's are: 1-32 noisy trials cannot fit them. A gait is
known to the GP by its row in the loop's table of every gait it has seen (the prior's
candidates, then each ask's perturbations and any gait a user told); the GP's input is that
row's index, so ``optimize_acqf_discrete`` chooses among indices and its ``X_avoid`` (the
tried gaits) compares one number per candidate rather than 56. Each :meth:`Adaptation.ask`
builds the GP on the trials so far and maximizes the acquisition (UCB, :math:`\\mu +
\\kappa\\sigma`, or ``qLogNoisyExpectedImprovement``) over every candidate not yet tried.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from botorch.acquisition import UpperConfidenceBound, qLogNoisyExpectedImprovement
from botorch.exceptions import InputDataError
from botorch.models import SingleTaskGP
from botorch.optim import optimize_acqf_discrete
from botorch.posteriors import GPyTorchPosterior
from botorch.sampling import SobolQMCNormalSampler
from botorch.settings import validate_input_scaling
from gpytorch.distributions import MultivariateNormal
from gpytorch.kernels import Kernel
from gpytorch.means import Mean
from linear_operator.operators import DiagLinearOperator
from torch import Tensor

from ..cpg import NUM_PARAMS, param_bounds, validate_params
from .priors import Prior, normalize_params

__all__ = ["ACQUISITIONS", "Adaptation", "Gait", "GaitTable", "PriorMean", "ResidualGP",
           "ResidualKernel", "Trial", "matern52"]

ACQUISITIONS = ("ucb", "qlognei")
RECOMMENDATIONS = ("mean", "lcb")


@dataclass(frozen=True, eq=False)
class Gait:
    """A gait the loop proposes or was told about (compared by identity: the loop hands out
    one object per gait).

    Attributes:
        params: ``48`` CPG parameters.
        source: the prior's source (``map``, ``library``, ``learned``), ``refine`` (a
            perturbation of the recommended gait) or ``user`` (told without being asked).
        label: which one, e.g. ``map 17``, ``refined from trial 3``.
        features: ``d`` the prior's kernel features.
        prior_mean: the prior's predicted reward.
        prior_sd: the prior's uncertainty.
    """

    params: Tensor
    source: str
    label: str
    features: Tensor
    prior_mean: float
    prior_sd: float


@dataclass(frozen=True, eq=False)
class Trial:
    """One trial: the gait, its reward (eq. 4; a mean over the trial's rollouts) and,
    when measured, its duty factors (``6``)."""

    gait: Gait
    reward: float
    descriptor: Tensor | None = None


class GaitTable:
    """Every gait the loop knows, one row each: ``[m, u, f (d), z (48)]`` (prediction,
    uncertainty, features, unit-cube parameters), ``M x (2 + d + 48)``; it only grows (into
    a buffer that doubles, so an ask's perturbations do not copy the whole table)."""

    def __init__(self, rows: Tensor) -> None:
        self._buffer, self._size = rows, len(rows)

    @property
    def rows(self) -> Tensor:
        return self._buffer[:self._size]

    def lookup(self, index: Tensor) -> Tensor:
        """The rows of ``index`` (``... x 1`` floats holding row numbers), ``... x D``."""
        return self._buffer[index[..., 0].long()]

    def append(self, rows: Tensor) -> Tensor:
        """Add rows; returns their indices, ``n x 1``."""
        start, end = self._size, self._size + len(rows)
        if end > len(self._buffer):
            grown = self._buffer.new_empty(max(end, 2 * len(self._buffer)),
                                           self._buffer.shape[1])
            grown[:start] = self.rows
            self._buffer = grown
        self._buffer[start:end] = rows
        self._size = end
        return torch.arange(start, end, dtype=rows.dtype).unsqueeze(1)


class PriorMean(Mean):
    """The GP's mean: the prior's prediction (column 0 of the gait's row)."""

    def __init__(self, table: GaitTable) -> None:
        super().__init__()
        self.table = table

    def forward(self, x: Tensor) -> Tensor:
        return self.table.lookup(x)[..., 0]


def matern52(x1: Tensor, x2: Tensor, lengthscale: float) -> Tensor:
    """Matérn 5/2 correlation, ``... x n x m``, of ``x1`` (``... x n x k``) and ``x2``
    (``... x m x k``): :math:`(1 + \\sqrt5 r + \\tfrac53 r^2)\\,e^{-\\sqrt5 r}`,
    :math:`r = \\lVert x_1 - x_2 \\rVert / \\ell`."""
    r = torch.cdist(x1 / lengthscale, x2 / lengthscale) * math.sqrt(5)
    return (1 + r + r.square() / 3) * torch.exp(-r)


class ResidualKernel(Kernel):
    """The covariance above between gaits given by their table rows, with fixed
    hyperparameters (nothing is fitted: IT&E's are fixed too).

    Args:
        table: the gaits' rows.
        num_features: ``d``.
        lengthscale: :math:`\\ell`, over the features.
        local_weight: :math:`w`.
        local_lengthscale: :math:`\\ell_z`, over the unit-cube parameters.
    """

    def __init__(self, table: GaitTable, num_features: int, lengthscale: float,
                 local_weight: float, local_lengthscale: float) -> None:
        super().__init__()
        self.table, self.num_features = table, num_features
        self.feature_lengthscale = float(lengthscale)
        self.local_weight, self.local_lengthscale = float(local_weight), float(local_lengthscale)

    def forward(self, x1: Tensor, x2: Tensor, diag: bool = False, **params) -> Tensor:
        return self.between(self.table.lookup(x1), self.table.lookup(x2), diag)

    def between(self, r1: Tensor, r2: Tensor, diag: bool = False) -> Tensor:
        """The covariance of gaits given by their rows (``... x n x D``, ``... x m x D``)."""
        u1, u2 = r1[..., 1], r2[..., 1]
        if diag:  # both correlations are 1 at zero distance
            return u1 * u2 * (1 + self.local_weight)
        f = slice(2, 2 + self.num_features)
        k = matern52(r1[..., f], r2[..., f], self.feature_lengthscale)
        if self.local_weight:
            z = slice(2 + self.num_features, None)
            k = k + self.local_weight * matern52(r1[..., z], r2[..., z], self.local_lengthscale)
        return u1.unsqueeze(-1) * k * u2.unsqueeze(-2)


class ResidualGP(SingleTaskGP):
    """``SingleTaskGP`` whose marginal posteriors (``q = 1``, no gradient) are computed in
    closed form from one Cholesky factor of the trials' covariance.

    Equal to the parent's posterior (a test checks it); gpytorch would solve one batch of
    ``1 x 1`` posteriors per candidate, ~10x slower over 10,000 candidates. Everything else
    (joint posteriors for ``qLogNoisyExpectedImprovement``, gradients) is the parent's.
    """

    def posterior(self, X: Tensor, observation_noise=False, posterior_transform=None,
                  **kwargs):
        if X.dim() < 2 or X.shape[-2] != 1 or observation_noise is not False \
                or posterior_transform is not None or torch.is_grad_enabled():
            return super().posterior(X, observation_noise=observation_noise,
                                     posterior_transform=posterior_transform, **kwargs)
        mean, variance = self.marginal(X.reshape(-1, X.shape[-1]))
        shape = X.shape[:-1]
        return GPyTorchPosterior(MultivariateNormal(
            mean.reshape(shape), DiagLinearOperator(variance.reshape(shape))))

    def marginal(self, x: Tensor) -> tuple[Tensor, Tensor]:
        """Posterior mean and variance of the expected reward at each input (``n x 1``),
        each ``n``."""
        kernel, table = self.covar_module, self.covar_module.table
        if not hasattr(self, "_factor"):
            train = self._train_rows = table.lookup(self.train_inputs[0])
            noise = self.likelihood.noise.reshape(-1).expand(len(train))
            self._factor = torch.linalg.cholesky(kernel.between(train, train)
                                                 + torch.diag_embed(noise))
            residual = (self.train_targets - train[:, 0]).unsqueeze(-1)
            self._alpha = torch.cholesky_solve(residual, self._factor)
        rows = table.lookup(x)
        cross = kernel.between(rows, self._train_rows)
        mean = rows[:, 0] + (cross @ self._alpha).squeeze(-1)
        v = torch.linalg.solve_triangular(self._factor, cross.T, upper=False)
        variance = kernel.between(rows, rows, diag=True) - v.square().sum(0)
        return mean, variance.clamp_min(1e-12)


class Adaptation:
    """Ask/tell Bayesian optimization of a gait for one robot and terrain.

    >>> loop = Adaptation(prior, max_trials=16)           # doctest: +SKIP
    >>> while not loop.done:                              # doctest: +SKIP
    ...     gait = loop.ask()
    ...     loop.tell(gait, my_robot_reward(gait.params))
    >>> loop.best().params                                # doctest: +SKIP

    Args:
        prior: the candidates and their predictions (:mod:`dcgait.adapt.priors`); candidates
            with the same parameters count once.
        noise_sd: standard deviation of one trial's reward about its expectation (one
            rollout: about 0.3; a mean of ``r`` rollouts: ``0.3 / sqrt(r)``).
        acquisition: ``ucb`` (IT&E's) or ``qlognei`` (``qLogNoisyExpectedImprovement``).
        kappa: UCB's weight on the posterior standard deviation (IT&E: 0.05).
        local_weight: :math:`w`, the share of a gait's residual variance its parameters
            explain beyond its features (0: none, and no perturbations are proposed).
        local_lengthscale: :math:`\\ell_z`, over the unit-cube parameters.
        refine: perturbations of the recommended gait added to the candidates per ask.
        refine_sd: their standard deviation per parameter, as a fraction of its range.
        stop_ratio: stop once the recommended gait's posterior mean reaches this fraction
            of the highest posterior mean of any candidate (IT&E's rule with 0.9, on
            posterior means since one noisy trial says little); ``None``: only the budget.
        max_trials: the trial budget.
        recommend: ``mean`` (the tried gait of the highest posterior mean) or ``lcb`` (of
            the highest mean minus one posterior SD: a gait one lucky trial put on top has
            a wide posterior, one tried more, or near other good trials, a narrow one).
        hold: if > 0, the first trial's gait stays recommended until the rule's pick has a
            posterior mean above it by ``hold`` SDs of their difference (from the marginal
            SDs, so wider than the joint posterior's): with two noisy trials a challenger
            the prior favours must win by more than their noise.
        seed: seeds the perturbations and qLogNEI's samples (the loop is repeatable).
        dtype: of the GP's tensors.
    """

    def __init__(self, prior: Prior, noise_sd: float = 0.3, acquisition: str = "ucb",
                 kappa: float = 0.05, local_weight: float = 0.25,
                 local_lengthscale: float = 0.5, refine: int = 256, refine_sd: float = 0.05,
                 stop_ratio: float | None = 0.9, max_trials: int = 20,
                 recommend: str = "mean", hold: float = 0.0, seed: int = 0,
                 dtype: torch.dtype = torch.float64) -> None:
        if acquisition not in ACQUISITIONS:
            raise ValueError(f"acquisition={acquisition!r}: choose one of {list(ACQUISITIONS)}")
        if recommend not in RECOMMENDATIONS:
            raise ValueError(f"recommend={recommend!r}: choose one of {list(RECOMMENDATIONS)}")
        for name, value, positive in (("noise_sd", noise_sd, True), ("kappa", kappa, False),
                                      ("local_weight", local_weight, False),
                                      ("local_lengthscale", local_lengthscale, True),
                                      ("refine_sd", refine_sd, True), ("hold", hold, False)):
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value) or value < 0 or (positive and value == 0):
                raise ValueError(f"{name}={value!r}: need a finite number "
                                 + ("> 0" if positive else ">= 0"))
        for name, value, low in (("refine", refine, 0), ("max_trials", max_trials, 1)):
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise ValueError(f"{name}={value!r}: need an integer >= {low}")
        if stop_ratio is not None and (isinstance(stop_ratio, bool)
                                       or not isinstance(stop_ratio, (int, float))
                                       or not 0 < stop_ratio <= 1):
            raise ValueError(f"stop_ratio={stop_ratio!r}: need a number in (0, 1] or null")
        self.prior = prior
        self.noise_sd, self.acquisition, self.kappa = float(noise_sd), acquisition, float(kappa)
        self.local_weight, self.local_lengthscale = float(local_weight), float(local_lengthscale)
        self.refine = refine if local_weight > 0 else 0
        self.refine_sd, self.stop_ratio, self.max_trials = refine_sd, stop_ratio, max_trials
        self.seed, self.dtype, self.recommend = int(seed), dtype, recommend
        self.hold = float(hold)
        self.trials: list[Trial] = []
        c = prior.candidates()
        self._gaits: list[Gait] = []  # row -> gait
        self._rows: dict[bytes, int] = {}  # parameters -> row
        keep = [i for i, p in enumerate(c.params)
                if self._remember(Gait(p, prior.source, c.labels[i], c.features[i],
                                       float(c.mean[i]), float(c.sd[i])))]
        self.table = GaitTable(self._encode(c.params[keep], c.features[keep], c.mean[keep],
                                            c.sd[keep]))
        self._num_prior = len(keep)
        self._trial_rows: list[int] = []
        self._perturbations: Tensor | None = None  # this ask's rows, n x 1
        self._model: ResidualGP | None = None

    # -- the loop -------------------------------------------------------------------------

    def ask(self) -> Gait:
        """The next gait to try: the untried candidate (the prior's, or a perturbation of
        the recommended gait) with the highest acquisition value. Before any trial that is
        the highest prior UCB, :math:`m + \\kappa u \\sqrt{1 + w}` (qLogNEI needs a trial).

        Raises:
            ValueError: every candidate has been tried.
        """
        choices = self._choices()
        if not self.trials:
            rows = self.table.rows[:self._num_prior]
            spread = rows[:, 1] * math.sqrt(1 + self.local_weight)
            return self._gaits[int((rows[:, 0] + self.kappa * spread).argmax())]
        try:
            with torch.no_grad():
                # UCB's marginal posteriors of every candidate fit in one batch
                batch = len(choices) if self.acquisition == "ucb" else 2048
                x, _ = optimize_acqf_discrete(self._acquisition(), q=1, choices=choices,
                                              max_batch_size=batch, X_avoid=self._train_x())
        except InputDataError:
            raise ValueError(f"every one of the {len(choices)} candidates has been tried; "
                             f"give a larger prior or set refine > 0") from None
        return self._gaits[int(x[0, 0])]

    def tell(self, gait: Gait | Tensor, reward: float, descriptor: Tensor | None = None,
             ) -> Trial:
        """Record a trial: ``gait`` (from :meth:`ask`, or any ``48`` parameter vector),
        its ``reward`` and optionally its measured duty factors (``6``)."""
        params = gait.params if isinstance(gait, Gait) else torch.as_tensor(gait)
        params = params.to(torch.float64)
        if params.shape != (NUM_PARAMS,):
            raise ValueError(f"gait: expected 48 parameters, got shape {tuple(params.shape)}")
        validate_params(params)
        try:  # a Python, NumPy or 0-d torch number
            value = float(reward) if not isinstance(reward, (bool, str)) else math.nan
        except (TypeError, ValueError):
            value = math.nan
        if not math.isfinite(value):
            raise ValueError(f"reward={reward!r}: need a finite number")
        if descriptor is not None:
            descriptor = torch.as_tensor(descriptor, dtype=torch.float64)
            if descriptor.shape != (6,):
                raise ValueError(f"descriptor: expected 6 duty factors, got shape "
                                 f"{tuple(descriptor.shape)}")
        row = self._rows.get(params.numpy().tobytes())
        if row is None:  # a gait the loop never proposed: the prior places it
            features, mean, sd = self.prior.describe(params, descriptor)
            self._add([Gait(params, "user", f"user gait {len(self.trials) + 1}",
                            features.to(torch.float64), mean, sd)])
            row = len(self._gaits) - 1
        trial = Trial(self._gaits[row], value, descriptor)
        self.trials.append(trial)
        self._trial_rows.append(row)
        self._model, self._perturbations = None, None
        return trial

    def best(self) -> Gait:
        """The recommended gait: the tried gait with the highest posterior mean (``lcb``:
        mean minus SD), not the luckiest trial, unless ``hold`` keeps the first trial's;
        before any trial, the candidate with the highest prediction."""
        if not self.trials:
            return self._gaits[int(self.table.rows[:self._num_prior, 0].argmax())]
        mean, sd = self._posterior(self._train_x())
        score = mean - sd if self.recommend == "lcb" else mean
        pick = int(score.argmax())
        if self.hold > 0 and mean[pick] - mean[0] <= self.hold * (sd[pick] ** 2
                                                                   + sd[0] ** 2).sqrt():
            pick = 0
        return self._gaits[self._trial_rows[pick]]

    def predict(self, gaits: list[Gait]) -> tuple[Tensor, Tensor]:
        """Posterior mean and standard deviation of each gait's expected reward (each
        ``n``); the gaits must be known to the loop (asked, told or the prior's)."""
        rows = [self._rows.get(g.params.to(torch.float64).numpy().tobytes()) for g in gaits]
        if None in rows:
            raise ValueError("predict: a gait the loop has never seen; tell it first")
        return self._posterior(torch.tensor(rows, dtype=self.dtype).unsqueeze(1))

    def highest_prediction(self) -> float:
        """The highest posterior mean over every current candidate (the prior's, this ask's
        perturbations and the tried gaits): what IT&E's stopping rule compares the best gait
        with."""
        rows = torch.cat([self._choices(), self._train_x()]) if self.trials else self._choices()
        return float(self._posterior(rows)[0].max())

    @property
    def stop_reason(self) -> str | None:
        """``budget``, ``ratio`` (the recommended gait's posterior mean reached
        ``stop_ratio`` of the highest prediction, which is positive) or ``None``."""
        if len(self.trials) >= self.max_trials:
            return "budget"
        if self.stop_ratio is None or not self.trials:
            return None
        highest = self.highest_prediction()
        best = float(self.predict([self.best()])[0])
        return "ratio" if highest > 0 and best >= self.stop_ratio * highest else None

    @property
    def done(self) -> bool:
        """Whether the loop should stop (:attr:`stop_reason`)."""
        return self.stop_reason is not None

    # -- internals ------------------------------------------------------------------------

    def _encode(self, params: Tensor, features: Tensor, mean: Tensor, sd: Tensor) -> Tensor:
        return torch.cat([mean.reshape(-1, 1), sd.reshape(-1, 1), features,
                          normalize_params(params)], dim=1).to(self.dtype)

    def _remember(self, gait: Gait) -> bool:
        """Index a new gait by its parameters; False if the loop knows them already."""
        key = gait.params.to(torch.float64).numpy().tobytes()
        if key in self._rows:
            return False
        self._rows[key] = len(self._gaits)
        self._gaits.append(gait)
        return True

    def _add(self, gaits: list[Gait]) -> Tensor:
        """Append gaits the loop has not seen; their rows, ``n x 1``."""
        gaits = [g for g in gaits if self._remember(g)]
        if not gaits:
            return torch.zeros(0, 1, dtype=self.dtype)
        return self.table.append(self._encode(
            torch.stack([g.params for g in gaits]), torch.stack([g.features for g in gaits]),
            torch.tensor([g.prior_mean for g in gaits], dtype=torch.float64),
            torch.tensor([g.prior_sd for g in gaits], dtype=torch.float64)))

    def _train_x(self) -> Tensor:
        return torch.tensor(self._trial_rows, dtype=self.dtype).unsqueeze(1)

    def _choices(self) -> Tensor:
        """The rows (``C x 1``) of the prior's candidates and this ask's perturbations."""
        if self._perturbations is None:
            self._perturbations = self._perturb()
        prior = torch.arange(self._num_prior, dtype=self.dtype).unsqueeze(1)
        return torch.cat([prior, self._perturbations])

    def _perturb(self) -> Tensor:
        """Gaussian perturbations of the recommended gait's parameters, clipped to the
        paper's ranges; each keeps its parent's features and prediction."""
        if not self.trials or not self.refine:
            return torch.zeros(0, 1, dtype=self.dtype)
        parent = self.best()
        trial = 1 + next(i for i, r in enumerate(self._trial_rows) if self._gaits[r] is parent)
        g = torch.Generator().manual_seed(self.seed * 1000 + len(self.trials))
        lo, hi = param_bounds()
        step = self.refine_sd * (hi - lo) * torch.randn(self.refine, NUM_PARAMS, generator=g,
                                                        dtype=torch.float64)
        params = torch.minimum(torch.maximum(parent.params + step, lo), hi)
        return self._add([Gait(p, "refine", f"refined from trial {trial}", parent.features,
                               parent.prior_mean, parent.prior_sd) for p in params])

    def _posterior(self, x: Tensor) -> tuple[Tensor, Tensor]:
        """Posterior mean and standard deviation at rows ``x`` (``n x 1``), each ``n``."""
        if not self.trials:
            rows = self.table.lookup(x)
            return rows[:, 0], rows[:, 1] * math.sqrt(1 + self.local_weight)
        with torch.no_grad():
            mean, variance = self._fitted().marginal(x)
        return mean, variance.sqrt()

    def _fitted(self) -> ResidualGP:
        """The GP on the trials so far (built once per trial; nothing is fitted)."""
        if self._model is None:
            y = torch.tensor([[t.reward] for t in self.trials], dtype=self.dtype)
            kernel = ResidualKernel(self.table, self.table.rows.shape[1] - 2 - NUM_PARAMS,
                                    self.prior.lengthscale, self.local_weight,
                                    self.local_lengthscale)
            with validate_input_scaling(False):
                self._model = ResidualGP(self._train_x(), y,
                                         torch.full_like(y, self.noise_sd ** 2),
                                         covar_module=kernel,
                                         mean_module=PriorMean(self.table),
                                         outcome_transform=None).eval()
        return self._model

    def _acquisition(self):
        model = self._fitted()
        if self.acquisition == "ucb":
            return UpperConfidenceBound(model, beta=self.kappa ** 2)
        sampler = SobolQMCNormalSampler(torch.Size([64]), seed=self.seed + len(self.trials))
        return qLogNoisyExpectedImprovement(model, self._train_x(), sampler=sampler)
