"""A steady-state genetic algorithm over the 48 CPG parameters (the paper's offline learner).

Each step breeds ``offspring`` children and lets each one replace the current worst member
of the population if it is fitter — so the best individual is never lost (elitism) and
the population improves monotonically. A *generation* is ``population`` evaluations, as in
the paper's "population sizes 50–100, 10–40 generations".

Operators (all inside the paper's ranges, :data:`dcgait.cpg.PARAM_RANGES`):

- **selection**: two parents, each the fittest of ``tournament`` members drawn uniformly;
- **crossover**: uniform, per leg: each leg's 8 genes (a_i, b_i, K[i, :]) come from either
  parent with probability 1/2, which keeps one leg's oscillator settings together;
- **mutation**: each gene, with probability ``mutation_rate``, gets Gaussian noise of std
  ``mutation_scale`` times its range, then is clipped to the range;
- **replacement**: the child replaces the worst member if strictly fitter.

The initial population is uniform in the ranges, as the paper's; ``include_tripod`` puts
the hand-designed :func:`dcgait.cpg.tripod_params` into it as well. A *warm start*
(``initial``, e.g. the intact robot's gait when learning for a damaged one) replaces it:
the given gaits, then mutants of them in turn (the mutation operator below) up to
``population`` — a local search around what already works. Fitness is any callable
``N x 48 -> N``; :class:`RolloutFitness` is the median eq.-4 reward over seeded rollouts,
the same seeds for every candidate (common random numbers make candidates comparable).

With ``reevaluate`` = k > 0 the fitness is *resampled*: every steady-state step rolls its
children out on seeds of its own, and the k fittest members again on the same seeds, each
member's fitness being the median over all the rollouts it has had. On a fixed handful of
seeds, hundreds of candidates select the gait that those seeds favour (over the paper's
library, training fitness minus a fresh 8-rollout median: +0.375 on 3 fixed seeds, +0.126
resampled); a member
that stays on top now earns its place on tens of rollouts, and a child that was lucky once
is re-rolled as soon as it is among the k fittest. After the last step, the k fittest that
rest on their first rollouts alone are re-rolled until none does.
The fitness must then offer ``rewards(params, step) -> N x R`` (:class:`RolloutFitness`).
With ``shrink`` as well, a member's fitness is the posterior mean of its true median
(:func:`_posterior`) rather than its median: the best of hundreds of medians of 3 rollouts is
still an optimistic estimate of the gait it names, a posterior mean is not (on the tests'
noisy quadratic with the simulator's noise, the best member's overstatement falls from
+0.19 to +0.05).

A run checkpoints atomically after every generation (population, fitness, RNG state,
history); resuming from a checkpoint continues exactly where the run stopped, so an
interrupted-and-resumed run ends with the same result as an uninterrupted one.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from ._io import atomic_write
from .cpg import NUM_PARAMS, param_bounds, param_kinds, tripod_params
from .evaluators import Evaluator
from .robot import Morphology
from .sim import Terrain

CHECKPOINT_FORMAT = "dcgait.ga_checkpoint"


def random_params(n: int, generator: torch.Generator, symmetric: bool = True,
                  low: torch.Tensor | None = None, high: torch.Tensor | None = None,
                  ) -> torch.Tensor:
    """``n x 48`` parameter sets uniform in ``[low, high]`` (default: the paper's ranges).

    With ``symmetric`` (the paper's random baseline, Sec. IV) the coupling matrix is made
    symmetric with a zero diagonal: the upper triangle is drawn and mirrored.
    """
    lo, hi = param_bounds(torch.float64)
    lo = lo if low is None else torch.as_tensor(low, dtype=torch.float64)
    hi = hi if high is None else torch.as_tensor(high, dtype=torch.float64)
    params = lo + torch.rand(n, NUM_PARAMS, generator=generator, dtype=torch.float64) * (hi - lo)
    if symmetric:
        coupling = params.reshape(n, 6, 8)[:, :, 2:]
        upper = torch.triu(coupling, diagonal=1)
        params = params.reshape(n, 6, 8).clone()
        params[:, :, 2:] = upper + upper.transpose(1, 2)
        params = params.reshape(n, NUM_PARAMS)
    return params


@dataclass(frozen=True)
class GAConfig:
    """Settings of :class:`SteadyStateGA` (``conf/ga/default.yaml``)."""

    population: int = 50
    generations: int = 10
    offspring: int = 25
    tournament: int = 3
    mutation_rate: float = 0.15
    mutation_scale: float = 0.1
    include_tripod: bool = False
    rollouts: int = 3
    reselect: int = 0
    reselect_rollouts: int = 8
    reevaluate: int = 0
    shrink: bool = False

    def __post_init__(self) -> None:
        if not 2 <= self.population:
            raise ValueError(f"ga.population={self.population}: expected >= 2")
        if self.generations < 0:
            raise ValueError(f"ga.generations={self.generations}: expected >= 0")
        if not 1 <= self.offspring <= self.population:
            raise ValueError(f"ga.offspring={self.offspring}: expected in [1, population]")
        if self.population % self.offspring:
            raise ValueError(f"ga.offspring={self.offspring} must divide ga.population="
                             f"{self.population} (a generation is whole steps)")
        if not 1 <= self.tournament <= self.population:
            raise ValueError(f"ga.tournament={self.tournament}: expected in [1, population]")
        if not 0 <= self.mutation_rate <= 1 or self.mutation_scale < 0:
            raise ValueError("ga.mutation_rate must be in [0, 1] and ga.mutation_scale >= 0")
        if self.rollouts < 1:
            raise ValueError(f"ga.rollouts={self.rollouts}: expected >= 1")
        if not 0 <= self.reselect <= self.population:
            raise ValueError(f"ga.reselect={self.reselect}: expected in [0, population]")
        if not 0 <= self.reevaluate <= self.population:
            raise ValueError(f"ga.reevaluate={self.reevaluate}: expected in [0, population]")
        if self.shrink and not self.reevaluate:
            raise ValueError("ga.shrink needs ga.reevaluate > 0 (it weighs each member's "
                             "rollouts, which a fixed-seed GA does not keep)")
        if not 1 <= self.reselect_rollouts <= 50:
            raise ValueError(f"ga.reselect_rollouts={self.reselect_rollouts}: expected 1..50")

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_record(cls, record: dict) -> GAConfig:
        """The settings inside a library example's ``ga`` record (which also holds results)."""
        return cls(**{f.name: record[f.name] for f in fields(cls) if f.name in record})


class RolloutFitness:
    """Median eq.-4 reward of each candidate over ``len(seeds)`` seeded rollouts.

    Args:
        evaluator: where the rollouts run.
        morphology, terrain: the world.
        seeds: the rollout seeds, shared by every candidate.
        step_seeds: ``step -> seeds`` for a resampled GA (``GAConfig.reevaluate``); None:
            every step uses ``seeds``.
    """

    def __init__(self, evaluator: Evaluator, morphology: Morphology, terrain: Terrain,
                 seeds: list[int], step_seeds: Callable[[int], list[int]] | None = None,
                 ) -> None:
        self.evaluator, self.morphology, self.terrain = evaluator, morphology, terrain
        self.seeds = [int(s) for s in seeds]
        self.step_seeds = step_seeds

    def rewards(self, params: torch.Tensor, step: int | None = None) -> torch.Tensor:
        """``N x R`` rewards of ``params`` (``N x 48``) on the seeds of ``step``."""
        seeds = self.seeds if step is None or self.step_seeds is None else \
            [int(s) for s in self.step_seeds(step)]
        n, r = params.shape[0], len(seeds)
        results = self.evaluator.evaluate(self.morphology, self.terrain,
                                          params.repeat_interleave(r, dim=0), seeds * n)
        return torch.tensor([res.reward for res in results], dtype=torch.float64).reshape(n, r)

    def __call__(self, params: torch.Tensor) -> torch.Tensor:
        return torch.from_numpy(np.median(self.rewards(params).numpy(), axis=1))


class SteadyStateGA:
    """Steady-state GA with checkpoint and resume.

    Args:
        fitness: ``N x 48 -> N`` (float64), higher is better.
        config: GA settings.
        seed: seeds every random draw of the GA.
        checkpoint: file written after every generation and resumed from if present.
        log_dir: TensorBoard directory (best / median fitness, parameter histograms).
        initial: ``k x 48`` gaits to start from (a warm start), ``k <= population``; None: a
            uniform population.
    """

    def __init__(self, fitness: Callable[[torch.Tensor], torch.Tensor], config: GAConfig,
                 seed: int = 0, checkpoint: Path | str | None = None,
                 log_dir: Path | str | None = None, initial: torch.Tensor | None = None,
                 ) -> None:
        self.fitness, self.config, self.seed = fitness, config, int(seed)
        self.initial = None if initial is None else _check_initial(initial, config)
        self.checkpoint = Path(checkpoint) if checkpoint else None
        self.log_dir = log_dir
        self.lo, self.hi = param_bounds(torch.float64)
        self.kinds = torch.tensor(param_kinds())
        self.generator = torch.Generator().manual_seed(self.seed)
        self.population = torch.empty(0, NUM_PARAMS, dtype=torch.float64)
        self.scores = torch.empty(0, dtype=torch.float64)
        self.generation = 0
        self.step = 0  # steady-state steps taken; the initial population is step 0
        self.samples: list[torch.Tensor] = []  # resampled GA: each member's rewards so far
        # shrunk fitness: each member's cohort (0: the initial population, 1: a child) and
        # the first-rollout medians of each cohort, which fit the cohort's prior
        self.cohorts: list[int] = []
        self.born: list[list[float]] = [[], []]
        self.closed = False  # resampled GA: the leaders' closing re-evaluation is done
        self.history: list[dict] = []
        self._writer = None

    # -- state ---------------------------------------------------------------------------
    def state_dict(self) -> dict:
        return {"format": CHECKPOINT_FORMAT, "config": self.config.to_dict(), "seed": self.seed,
                "population": self.population, "scores": self.scores,
                "generation": self.generation, "rng": self.generator.get_state(),
                "history": self.history, "step": self.step, "samples": self.samples,
                "closed": self.closed, "cohorts": self.cohorts,
                "born": [torch.tensor(b, dtype=torch.float64) for b in self.born]}

    def load_state_dict(self, state: dict) -> None:
        if state.get("format") != CHECKPOINT_FORMAT:
            raise ValueError("GA checkpoint: not a dcgait GA checkpoint")
        if GAConfig.from_record(state["config"]) != self.config or state["seed"] != self.seed:
            raise ValueError("GA checkpoint: it was written with other GA settings or seed; "
                             "delete it or use the settings it was made with")
        self.population, self.scores = state["population"], state["scores"]
        self.generation, self.history = int(state["generation"]), list(state["history"])
        self.generator.set_state(state["rng"])
        self.step, self.samples = int(state.get("step", 0)), list(state.get("samples", []))
        self.closed = bool(state.get("closed", False))
        self.cohorts = [int(c) for c in state.get("cohorts", [0] * len(self.samples))]
        self.born = [b.tolist() for b in state.get("born", [])] or [[], []]

    def _save(self) -> None:
        if self.checkpoint is None:
            return
        state = self.state_dict()
        atomic_write(self.checkpoint, lambda f: torch.save(state, f))

    def _resume(self) -> bool:
        if self.checkpoint is None or not self.checkpoint.exists():
            return False
        try:
            state = torch.load(self.checkpoint, weights_only=True)
        except Exception as e:  # a truncated or foreign file: say which and how to fix it
            first_line = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
            raise ValueError(f"GA checkpoint {self.checkpoint}: unreadable ({first_line[:80]}); "
                             f"delete it to start over") from None
        try:
            self.load_state_dict(state)
        except ValueError as error:  # name the file: a user deletes files, not messages
            raise ValueError(str(error).replace("GA checkpoint:", f"GA checkpoint "
                                                f"{self.checkpoint}:", 1)) from None
        return True

    # -- operators -----------------------------------------------------------------------
    def _uniform(self, n: int) -> torch.Tensor:
        u = torch.rand(n, NUM_PARAMS, generator=self.generator, dtype=torch.float64)
        return self.lo + u * (self.hi - self.lo)

    def _tournament(self) -> int:
        cfg = self.config
        picks = torch.randint(0, self.population.shape[0], (cfg.tournament,),
                              generator=self.generator)
        return int(picks[torch.argmax(self.scores[picks])])

    def _child(self) -> torch.Tensor:
        mother, father = self.population[self._tournament()], self.population[self._tournament()]
        from_father = (torch.rand(6, generator=self.generator) < 0.5).repeat_interleave(8)
        return self._mutant(torch.where(from_father, father, mother))

    def _mutant(self, params: torch.Tensor) -> torch.Tensor:
        cfg = self.config
        mutate = torch.rand(NUM_PARAMS, generator=self.generator) < cfg.mutation_rate
        noise = torch.randn(NUM_PARAMS, generator=self.generator, dtype=torch.float64)
        child = params + mutate * noise * cfg.mutation_scale * (self.hi - self.lo)
        return torch.minimum(torch.maximum(child, self.lo), self.hi)

    def _initial_population(self) -> torch.Tensor:
        cfg = self.config
        if self.initial is not None:
            k = self.initial.shape[0]
            mutants = [self._mutant(self.initial[i % k]) for i in range(cfg.population - k)]
            return torch.cat([self.initial, *(m[None] for m in mutants)])
        population = self._uniform(cfg.population)
        if cfg.include_tripod:
            population[0] = tripod_params()
        return population

    # -- run -----------------------------------------------------------------------------
    def run(self, progress: bool = True) -> tuple[torch.Tensor, float]:
        """Run (or resume) to ``config.generations``; returns the best ``48`` and its fitness."""
        cfg = self.config
        if self.log_dir is not None:
            from torch.utils.tensorboard import SummaryWriter

            self._writer = SummaryWriter(str(self.log_dir))
        if not self._resume():
            self.population = self._initial_population()
            if cfg.reevaluate:
                self.samples = list(self._sample(self.population))
                self.cohorts = [0] * len(self.samples)
                self.born = [[_median(r) for r in self.samples], []]
                self.scores = self._scores(self._noise_model())
            else:
                self.scores = self._evaluate(self.population)
            self._log()
            self._save()
        steps_per_generation = cfg.population // cfg.offspring
        bar = tqdm(total=cfg.generations, initial=self.generation, disable=not progress,
                   desc="GA generations", leave=False)
        while self.generation < cfg.generations:
            for _ in range(steps_per_generation):
                children = torch.stack([self._child() for _ in range(cfg.offspring)])
                if cfg.reevaluate:
                    self._resampled_step(children)
                    continue
                for child, score in zip(children, self._evaluate(children)):
                    worst = int(torch.argmin(self.scores))
                    if score > self.scores[worst]:
                        self.population[worst], self.scores[worst] = child, score
            self.generation += 1
            self._log()
            self._save()
            bar.update(1)
            bar.set_postfix(best=f"{self.scores.max():.3f}")
        bar.close()
        if cfg.reevaluate and not self.closed:
            self._close()
        if self._writer is not None:
            self._writer.close()
            self._writer = None
        best = int(torch.argmax(self.scores))
        return self.population[best].clone(), float(self.scores[best])

    def leaders(self, k: int) -> tuple[torch.Tensor, torch.Tensor]:
        """The ``k`` fittest members, best first: ``k x 48`` and their ``k`` fitnesses."""
        order = self._order()[:k]
        return self.population[order].clone(), self.scores[order].clone()

    def rollout_counts(self, k: int) -> list[int]:
        """How many rollouts the fitness of each of the ``k`` fittest rests on, best first."""
        if not self.config.reevaluate:
            return [self.config.rollouts] * min(k, len(self.scores))
        return [len(self.samples[int(i)]) for i in self._order()[:k]]

    def _order(self) -> torch.Tensor:
        return torch.argsort(self.scores, descending=True, stable=True)

    def _close(self) -> None:
        """Re-roll the ``reevaluate`` fittest that rest on their first rollouts only, until
        none does: a re-rolled leader that falls back lets such a member rise."""
        k, first = self.config.reevaluate, self.config.rollouts
        empty = torch.empty(0, NUM_PARAMS, dtype=torch.float64)
        for _ in range(self.config.population):
            unconfirmed = [m for m in self._order()[:k].tolist() if len(self.samples[m]) <= first]
            if not unconfirmed:
                break
            self._resampled_step(empty, torch.tensor(unconfirmed))
        self.closed = True
        self._save()

    def _resampled_step(self, children: torch.Tensor, members: torch.Tensor | None = None,
                        ) -> None:
        """One step of the resampled GA: the children and ``members`` (default: the
        ``reevaluate`` fittest), all on the new step's seeds; then each child replaces the
        worst if fitter."""
        self.step += 1
        leaders = self._order()[:self.config.reevaluate] if members is None else members
        rewards = self._sample(torch.cat([children, self.population[leaders]]), self.step)
        n = children.shape[0]
        for i, member in enumerate(leaders.tolist()):
            self.samples[member] = torch.cat([self.samples[member], rewards[n + i]])
        self.born[1] = (self.born[1] + [_median(r) for r in rewards[:n]])[-self.config.population:]
        model = self._noise_model()
        self.scores = self._scores(model)
        for child, sample in zip(children, rewards[:n]):
            worst, score = int(torch.argmin(self.scores)), _posterior(sample, 1, model)
            if score > self.scores[worst]:
                self.population[worst], self.scores[worst] = child, score
                self.samples[worst], self.cohorts[worst] = sample.clone(), 1

    def _scores(self, model: tuple[float, list[tuple[float, float] | None]] | None,
                ) -> torch.Tensor:
        """Every member's fitness from its rollouts so far under ``model`` (resampled GA)."""
        return torch.tensor([_posterior(r, c, model) for r, c in zip(self.samples, self.cohorts)],
                            dtype=torch.float64)

    def _noise_model(self) -> tuple[float, list[tuple[float, float] | None]] | None:
        """With ``shrink``: the variance of one rollout about a member's median (pooled over
        the population's members) and, per cohort, the mean and variance of its true medians
        (those of its first medians less the noise's share); None without ``shrink`` or
        before there is enough to fit it."""
        if not self.config.shrink:
            return None
        spread = [r.numpy() for r in self.samples if len(r) > 1 and torch.isfinite(r).all()]
        dof = sum(len(r) - 1 for r in spread)
        if not dof:
            return None
        noise = float(sum(((r - r.mean()) ** 2).sum() for r in spread) / dof)
        priors = []
        for born in self.born:
            first = np.asarray([b for b in born if np.isfinite(b)])
            if len(first) < 2:  # no children yet: their scores wait for the first step
                priors.append(None)
                continue
            spread_of_true = first.var(ddof=1) - _median_noise(noise, self.config.rollouts)
            priors.append((float(first.mean()), max(float(spread_of_true), 1e-12)))
        return noise, priors

    def _sample(self, params: torch.Tensor, step: int = 0) -> torch.Tensor:
        rewards = torch.as_tensor(self.fitness.rewards(params, step), dtype=torch.float64)
        return torch.nan_to_num(rewards, nan=-torch.inf)

    def _evaluate(self, params: torch.Tensor) -> torch.Tensor:
        scores = torch.as_tensor(self.fitness(params), dtype=torch.float64)
        # A NaN would never be replaced and would poison every comparison.
        return torch.nan_to_num(scores, nan=-torch.inf)

    def _log(self) -> None:
        entry = {"generation": self.generation, "best": float(self.scores.max()),
                 "median": float(self.scores.median())}
        self.history.append(entry)
        if self._writer is None:
            return
        self._writer.add_scalar("ga/best_fitness", entry["best"], self.generation)
        self._writer.add_scalar("ga/median_fitness", entry["median"], self.generation)
        for k, name in enumerate(("a", "b", "k")):
            self._writer.add_histogram(f"params/{name}", self.population[:, self.kinds == k],
                                       self.generation)
        best = self.population[int(torch.argmax(self.scores))]
        self._writer.add_image("ga/best_gait_cycles", gait_image(best), self.generation,
                               dataformats="HW")


def gait_image(params: torch.Tensor, seconds: float = 2.0, size: int = 64) -> torch.Tensor:
    """The six oscillators' trajectories of a gait (``48``), one ``size x size`` panel per leg
    side by side, white on black (``size x 6 size`` uint8; for TensorBoard). Each panel spans
    the paper's axis ranges, so a leg that does not swing is a vertical line, one that does
    not lift a horizontal one."""
    from .cpg import CPG, PARAM_RANGES

    steps = int(seconds * 120)
    x, y = CPG().integrate(params.reshape(1, NUM_PARAMS).double(), steps, 1.0 / 120)
    a_max, b_max = PARAM_RANGES["a"][1], PARAM_RANGES["b"][1]
    col = ((x[0] / (1.5 * a_max) + 0.5) * (size - 1)).round().long().clamp(0, size - 1)
    row = ((0.5 - y[0] / (1.5 * b_max)) * (size - 1)).round().long().clamp(0, size - 1)
    image = torch.zeros(size, 6 * size, dtype=torch.uint8)
    for leg in range(6):
        image[row[:, leg], col[:, leg] + leg * size] = 255
    return image


def _posterior(rewards: torch.Tensor, cohort: int,
               model: tuple[float, list[tuple[float, float] | None]] | None) -> float:
    """A member's fitness from its ``R`` rewards: their median, or under ``model``
    (:meth:`SteadyStateGA._noise_model`) the posterior mean of its true median.

    The median of n rollouts is modelled as the true median plus normal noise, the true
    median as drawn from a normal prior fitted to the member's cohort (the initial population,
    or the last ``population`` children bred). The posterior mean weighs the median by how
    many rollouts it rests on: a child that was lucky on its first rollouts is pulled toward
    its cohort, a leader re-rolled tens of times keeps its median, and the best member's
    fitness is no longer the luckiest of hundreds of noisy draws (a posterior mean is not
    biased by selecting on it, where the maximum of raw medians is).
    """
    median = _median(rewards)
    if model is None or model[1][cohort] is None or not np.isfinite(median):
        return median
    noise, priors = model
    prior_mean, prior_var = priors[cohort]
    weight = prior_var / (prior_var + _median_noise(noise, len(rewards)))
    return prior_mean + weight * (median - prior_mean)


def _median_noise(variance: float, n: int) -> float:
    """The variance of the median of ``n`` normal draws of ``variance`` (pi/2 asymptotically;
    exact for n = 1, 2)."""
    return variance * (1.0 if n <= 2 else np.pi / 2) / n


def _median(rewards: torch.Tensor) -> float:
    """The median of a 1-D tensor, the mean of the two middle values for an even count."""
    return float(np.median(rewards.numpy()))


def _check_initial(initial, config: GAConfig) -> torch.Tensor:
    """A warm start as a float64 ``k x 48`` inside the parameter ranges, or a one-line error."""
    initial = torch.as_tensor(initial, dtype=torch.float64)
    if initial.ndim == 1:
        initial = initial[None]
    if initial.ndim != 2 or initial.shape[1] != NUM_PARAMS or not \
            1 <= initial.shape[0] <= config.population:
        raise ValueError(f"GA initial: expected k x 48 gaits with 1 <= k <= ga.population="
                         f"{config.population}, got shape {tuple(initial.shape)}")
    lo, hi = param_bounds(torch.float64)
    if not torch.isfinite(initial).all() or (initial < lo).any() or (initial > hi).any():
        raise ValueError("GA initial: a warm-start gait is outside the parameter ranges "
                         "(dcgait.cpg.PARAM_RANGES)")
    return initial.clone()
