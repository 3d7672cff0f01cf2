"""The paper's experiments (Sec. IV–V, Figs. 5–6), and the questions it leaves open.

**Figures 5–6.** For each robot and obstacle height, four ways of choosing a gait, each judged
by ``rollouts`` seeded simulations (eq. 4):

1. ``ga``: the library's GA gait for that robot and height (the best-rewarded one when the
   library has several); heights the library lacks are learned with the library's GA settings
   (seed 0) and cached in a side library, never in the shipped one;
2. ``ga_flat``: the same robot's flat-ground GA gait;
3. ``random``: ``candidates`` parameter sets uniform in the range the GA's gaits span (per
   parameter, over the whole library), coupling symmetric with a zero diagonal; the one with
   the best median is kept;
4. ``graphical_model``: the ``candidates`` beams of the factor graph; the best median is kept.

Beyond the paper, with ``config.screen`` set, the same budget of rollouts spent on more
proposals (:func:`dcgait.verify.screen`): ``graphical_model_screened`` (the beams, then draws
from the model's per-parameter distributions) and ``random_screened`` (uniform draws, as
``random``), each judged on ``screen.screen_rollouts`` seeds and the ``screen.keep`` best on
the ``rollouts`` seeds too. The paper's beams differ in a few of 48 levels, so its protocol
judges nearly one gait eight times; the screened rival gets the same budget for choosing.

Every rollout is recorded; the statistics use the kept candidate's rollouts: medians with 95 %
bootstrap confidence intervals (scipy) and a two-way ANOVA of reward on method x height with
interaction (statsmodels).

**Sample efficiency.** The best median reward reached against rollouts spent, for sampling
from the graphical model's distribution (its beams first), uniform random sampling, CMA-ES,
the GA from scratch and the library's own gaits nearest context first (retrieval, as many as
the library has); each method's incumbent re-rolled on fresh seeds at a few budgets,
since the best-so-far of many candidates on 2 rollouts is mostly their luck.

**Generalization.** Leave one morphology out: train without any example of one robot, infer
for it, compare with random sampling under the same protocol (chosen on the protocol's
rollouts, judged on fresh ones).

**Which library gait transfers.** :meth:`Experiment.library_ceiling` rolls every library gait
out on each held-out context; :meth:`Experiment.cross_evaluation` every library gait in every
library context on seeds of their own, from which the transfer ranker
(:mod:`dcgait.transfer`) predicts a gait's reward in a context it was not learned for. Its
designs are chosen on the validation contexts from the ceiling's rollouts
(:func:`choose_transfer`); the chosen one is judged beside every rival on held-out contexts,
heights and robots (:meth:`Experiment.transfer_cell`).
"""

from __future__ import annotations

import math
import statistics
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from .._checks import is_int
from ..cpg import NUM_PARAMS, param_bounds
from ..evaluators import Evaluator
from ..factor_graph import FactorGraph, context_key, marginal_table, train
from ..features import Discretization, FeatureSpec, LabelledSet, retrieve
from ..ga import GAConfig, RolloutFitness, SteadyStateGA, random_params
from ..library import BehaviorLibrary, Example
from ..plans import learn_example
from ..proposers import Cell, Proposers
from ..robot import Morphology
from ..search import (
    beam_search,
    infer_beams,
    infer_candidates,
    rank_gaits,
    refine_gaits,
    table_candidates,
)
from ..seeds import SeedPlan
from ..sim import Terrain
from ..transfer import CrossEvaluation
from ..verify import check_screen_budget, median_reward, screen, verify
from .effects import compare, effect

METHODS = ("ga", "ga_flat", "random", "graphical_model")
SCREENED_METHODS = ("graphical_model_screened", "random_screened")
#: The baselines that say what the model adds over its own library (:meth:`Experiment.candidates`).
BASELINES = ("retrieval", "context_free", "ga_snapped")
#: The methods of Figs. 5-6, the baselines and the screened methods (:meth:`Experiment.candidates`).
PROPOSERS = Proposers("paper")


@PROPOSERS.register("ga", "GA (in environment)")
def ga_proposal(study, cell: Cell, generator: torch.Generator) -> torch.Tensor:
    """The GA gait of the cell (any study with ``ga_gait(robot, height)``), ``1 x 48``."""
    return study.ga_gait(cell.robot, cell.height).params_tensor()[None]


@PROPOSERS.register("ga_flat", "GA (flat ground)")
def _ga_flat(exp: Experiment, cell: Cell, generator: torch.Generator) -> torch.Tensor:
    return exp.ga_gait(cell.robot, 0.0).params_tensor()[None]


@PROPOSERS.register("random", "random")
def random_proposal(study, cell: Cell, generator: torch.Generator) -> torch.Tensor:
    """``config.candidates`` uniform gaits with symmetric coupling in the range the study's
    library spans (``random_low``, ``random_high``)."""
    return random_params(study.config.candidates, generator, symmetric=True,
                         low=study.random_low, high=study.random_high)


@PROPOSERS.register("graphical_model", "graphical model")
def _graphical_model(exp: Experiment, cell: Cell, generator: torch.Generator) -> torch.Tensor:
    return infer_beams(exp.model, exp.spec, exp.discretization, cell.robot, cell.height,
                       width=exp.config.candidates)[1]


@PROPOSERS.register("graphical_model_screened", "graphical model, screened", screened=True)
def _graphical_model_screened(exp: Experiment, cell: Cell, generator: torch.Generator
                              ) -> torch.Tensor:
    return gm_proposals(exp.model, exp.discretization, cell.robot, cell.height,
                        _screen_budget(exp)["candidates"], exp.config.candidates, generator)


@PROPOSERS.register("random_screened", "random, screened", screened=True)
def _random_screened(exp: Experiment, cell: Cell, generator: torch.Generator) -> torch.Tensor:
    return random_params(_screen_budget(exp)["candidates"], generator, symmetric=True,
                         low=exp.random_low, high=exp.random_high)


@PROPOSERS.register("retrieval", "retrieval (nearest library gaits)")
def _retrieval(exp: Experiment, cell: Cell, generator: torch.Generator) -> torch.Tensor:
    return retrieve(exp.library, exp.spec, cell.robot, cell.height, exp.config.candidates)


@PROPOSERS.register("context_free", "context-free (marginal levels)")
def _context_free(exp: Experiment, cell: Cell, generator: torch.Generator) -> torch.Tensor:
    levels, _ = beam_search(marginal_table(exp.library, exp.discretization),
                            exp.config.candidates)
    return exp.discretization.to_values(levels).double()


@PROPOSERS.register("ga_snapped", "GA gait on the 21-level grid")
def _ga_snapped(exp: Experiment, cell: Cell, generator: torch.Generator) -> torch.Tensor:
    gait = exp.ga_gait(cell.robot, cell.height).params_tensor()
    return exp.discretization.snap(gait)[None]


def _screen_budget(exp: Experiment) -> dict:
    if not exp.config.screen:
        raise ValueError("the screened methods need a screening budget (experiment.screen: "
                         "candidates, screen_rollouts, keep)")
    return exp.config.screen


#: Every method's label, the held-out contexts' variants included.
LABELS = {**PROPOSERS.labels(),
          "graphical_model_modes": "graphical model, whole library gaits",
          "graphical_model_first": "graphical model, first beam only",
          "graphical_model_modes_first": "graphical model, top library gait only",
          "graphical_model_gaits": "graphical model, whole library gaits as built",
          "graphical_model_gaits_first": "graphical model, top library gait as built",
          "graphical_model_refined": "graphical model, library gaits refined",
          "graphical_model_refined_first": "graphical model, top library gait refined",
          "retrieval_first": "retrieval, nearest gait only",
          "context_free_first": "context-free, first beam only",
          "transfer": "transfer ranker"}
#: the model's variants in :meth:`Experiment.leave_one_context_out`, each choosing among several
#: candidates
HELD_OUT_VARIANTS = ("graphical_model", "graphical_model_modes", "graphical_model_gaits",
                     "graphical_model_refined")
#: their and the library's one-candidate forms (what a robot gets from one query, no rollouts)
HELD_OUT_FIRST = {m: m + "_first" for m in (*HELD_OUT_VARIANTS, "retrieval", "context_free")}


@dataclass(frozen=True)
class ExperimentConfig:
    """``conf/experiment/*.yaml``."""

    robots: tuple[str, ...] = ("normal", "tall")
    heights: tuple[float, ...] = (0.0, 0.005, 0.01, 0.02, 0.03, 0.04, 0.05)
    rollouts: int = 8
    candidates: int = 8
    seed: int = 1_000_000
    efficiency_heights: tuple[float, ...] = (0.0, 0.02, 0.05)
    efficiency_budget: int = 64       # candidates per method
    efficiency_rollouts: int = 2      # rollouts per candidate
    generalization: bool = True
    generalization_heights: tuple[float, ...] = (0.0, 0.02, 0.05)
    filmstrip_height: float = 0.05
    bootstrap_resamples: int = 2000
    ga: dict = field(default_factory=dict)
    #: ``{candidates, screen_rollouts, keep}`` of the screened methods; empty: none
    screen: dict = field(default_factory=dict)
    #: also run :data:`BASELINES`
    baselines: bool = True
    #: leave-one-context-out over this many of the library's contexts (None: all; 0: none)
    held_out_contexts: int | None = None
    #: rollouts of every kept gait on fresh seeds (None: ``rollouts``); with n of them the
    #: smallest two-sided Wilcoxon p is 2 / 2**n, which Holm's first threshold over the
    #: cells must exceed for any win to be declared
    fresh_rollouts: int | None = None
    #: :func:`dcgait.factor_graph.split_contexts`: which held-out contexts choose the
    #: proposer (validation) and which judge it (test)
    split_seed: int = 0
    #: heights the library lacks, for ``dcgait reproduce``'s ``heights`` stage (Figs. 5-6 and
    #: its baselines there, the GA learned for each)
    lacking_heights: tuple[float, ...] = (0.015, 0.025, 0.035, 0.045)
    #: the transfer ranker's designs (:mod:`dcgait.transfer`), every combination tried and
    #: one chosen on the validation contexts: the distance's height and length scales
    #: (metres) and how many of its top gaits the protocol's rollouts choose among (more
    #: than ``candidates`` spends more rollouts than its rivals)
    transfer_height_scales: tuple[float, ...] = (0.005, 0.01, 0.02)
    transfer_length_scales: tuple[float, ...] = (0.05, 0.2)
    transfer_candidates: tuple[int, ...] = (1, 3, 8)
    #: rollouts of each library gait in each library context for the cross-evaluation
    #: (None: ``rollouts``)
    transfer_rollouts: int | None = None

    def __post_init__(self) -> None:
        check_screen_budget(self.screen, "experiment.screen")
        for name in ("transfer_height_scales", "transfer_length_scales"):
            values = getattr(self, name)
            if not values or not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                     and math.isfinite(v) and v > 0 for v in values):
                raise ValueError(f"experiment.{name}={list(values)!r}: give one or more "
                                 f"positive lengths in metres")
        if not self.transfer_candidates or not all(
                is_int(k) and k > 0 for k in self.transfer_candidates):
            raise ValueError(f"experiment.transfer_candidates={list(self.transfer_candidates)!r}"
                             f": give one or more positive counts")
        if self.transfer_rollouts is not None and not (is_int(self.transfer_rollouts)
                                                       and self.transfer_rollouts > 0):
            raise ValueError(f"experiment.transfer_rollouts={self.transfer_rollouts!r}: give a "
                             f"positive count, or null for experiment.rollouts")

    def methods(self) -> tuple[str, ...]:
        """The paper's four methods, then the screened ones when ``screen`` is set, then the
        baselines when ``baselines`` is."""
        return (METHODS + (SCREENED_METHODS if self.screen else ())
                + (BASELINES if self.baselines else ()))

    def to_dict(self) -> dict:
        return asdict(self)

    def at_lacking_heights(self) -> ExperimentConfig:
        """Figs. 5-6 alone, at :attr:`lacking_heights`."""
        return replace(self, heights=self.lacking_heights, efficiency_heights=(),
                       generalization=False, held_out_contexts=0)


class Experiment:
    """Everything one reproduction needs: the world, the library, the model, an evaluator.

    Args:
        library: the behavior library (the model was trained on it).
        model, spec, discretization: the trained factor graph.
        evaluator: where rollouts run.
        config: the protocol.
        terrain: the terrain settings other than the height.
        cache: side library for GA gaits of heights the library lacks.
    """

    def __init__(self, library: BehaviorLibrary, model: FactorGraph, spec: FeatureSpec,
                 discretization: Discretization, evaluator: Evaluator,
                 config: ExperimentConfig, terrain: dict | None = None,
                 cache: Path | None = None, train_config: dict | None = None) -> None:
        self.library, self.model, self.spec = library, model, spec
        self.discretization, self.evaluator, self.config = discretization, evaluator, config
        self.terrain = {k: v for k, v in (terrain or {}).items() if k != "obstacle_height"}
        self.cache = cache
        self.train_config = train_config
        self.plan = SeedPlan(config.seed)
        self.seeds = self.plan.protocol(config.rollouts)
        # every reported figure: the kept candidate again, on seeds no selection saw
        self.fresh_seeds = self.plan.fresh(config.fresh_rollouts or config.rollouts)
        self.screen_seeds = self.plan.screen(config.screen.get("screen_rollouts", 0))
        #: every library gait, ``N x 48``, library order
        self.gaits = torch.stack([ex.params_tensor() for ex in library])
        # "ranges that span the values obtained by the genetic algorithm for each parameter"
        self.random_low, self.random_high = self.gaits.min(0).values, self.gaits.max(0).values
        for ex in library:  # refuse an inconsistent GA now, not hours into a run
            self._learning_ga(ex.ga)

    def _learning_ga(self, record: dict) -> GAConfig:
        """The GA that learns a height the library lacks: the library's settings (an
        example's ``ga`` record) with ``experiment.ga`` over them.

        Raises:
            ValueError: one line naming the ``experiment.ga`` key and the library setting
                that disagree.
        """
        merged = {**GAConfig.from_record(record).to_dict(), **self.config.ga}
        try:
            return GAConfig(**merged)
        except ValueError as error:
            key = str(error).split("=")[0].split()[0].removeprefix("ga.")
            given = {k: merged[k] for k in ("population", "offspring", key) if k in merged}
            origin = ", ".join(f"{'experiment.ga' if k in self.config.ga else 'the library'}"
                               f".{k}={v}" for k, v in given.items())
            raise ValueError(f"experiment.ga: {error} ({origin}); set experiment.ga.{key} "
                             f"to agree") from None

    def world(self, height: float) -> Terrain:
        return Terrain(obstacle_height=height, **self.terrain)

    # -- the four methods ------------------------------------------------------------
    def ga_gait(self, robot: Morphology, height: float) -> Example:
        """The library's best GA gait for (robot, height), learning and caching it if absent."""
        found = self.library.select(robot.name, height)
        if found:
            return max(found, key=lambda ex: ex.reward)
        side = BehaviorLibrary.load(self.cache) if self.cache and self.cache.exists() \
            else BehaviorLibrary()
        cached = side.select(robot.name, height)
        if cached:
            return cached[0]
        ga = self._learning_ga(self.library.select(robot.name)[0].ga)
        example = learn_example(robot, self.world(height), ga, 0, self.evaluator,
                                progress=False)
        side.add(example)
        if self.cache:
            side.save(self.cache)
        return example

    def candidates(self, method: str, robot: Morphology, height: float,
                   generator: torch.Generator) -> torch.Tensor:
        """The parameter sets a method of :data:`PROPOSERS` proposes, ``n x 48``."""
        return PROPOSERS.propose(method, self, Cell(robot, height), generator)

    def figure(self, robot_name: str, progress=None) -> list[dict]:
        """Every rollout of the four methods over the heights, for one robot (Figs. 5–6)."""
        robot = Morphology.preset(robot_name)
        rows = []
        for h_index, height in enumerate(self.config.heights):
            for m_index, method in enumerate(self.config.methods()):
                generator = self.plan.cell_generator(h_index, m_index)
                params = self.candidates(method, robot, height, generator)
                rows += self._judge(method, robot_name, robot, height, params,
                                    screened=PROPOSERS[method].screened)
                if progress:
                    progress.update(1)
        return rows

    # -- sample efficiency -----------------------------------------------------------
    def efficiency(self, robot_name: str, height: float) -> tuple[dict, dict]:
        """Best median reward so far after each candidate, per method (same budget), and the
        incumbent (the best candidate so far) at each of :data:`EFFICIENCY_POINTS` re-rolled on
        the fresh seeds.

        Returns:
            ``traces`` ``{method: [best so far after candidate 1..budget]}`` (on the choosing
            rollouts) and ``fresh`` ``{method: [(candidates, fresh median), ...]}``.
        """
        cfg = self.config
        robot, world = Morphology.preset(robot_name), self.world(height)
        fitness = RolloutFitness(self.evaluator, robot, world,
                                 self.plan.efficiency(cfg.efficiency_rollouts))
        budget = cfg.efficiency_budget
        generator = self.plan.efficiency_generator()
        recorded = {method: Recorded(fitness) for method in EFFICIENCY_METHODS}
        recorded["graphical_model"](gm_proposals(self.model, self.discretization, robot,
                                                 height, budget, cfg.candidates, generator))
        levels, _ = table_candidates(marginal_table(self.library, self.discretization),
                                     cfg.candidates, budget, generator)
        recorded["context_free"](self.discretization.to_values(levels[:budget]).double())
        recorded["random"](random_params(budget, generator))
        cma_trace(recorded["cma_es"], budget, cfg.seed)
        ga_trace(recorded["ga_scratch"], budget, cfg.seed,
                 population=max(4, min(20, budget // 4 // 2 * 2)))
        recorded["retrieval"](retrieve(self.library, self.spec, robot, height, budget))
        again = RolloutFitness(self.evaluator, robot, world, self.fresh_seeds)
        traces, fresh = {}, {}
        for method, record in recorded.items():
            params, scores = record.candidates(budget)
            n = len(scores)  # retrieval has at most the library's gaits
            points = [c for c in EFFICIENCY_POINTS if c < n] + [n]
            traces[method] = running_best(scores)
            incumbents = [int(torch.argmax(scores[:c])) for c in points]
            distinct = sorted(set(incumbents))
            medians = dict(zip(distinct, again(params[distinct]).tolist()))
            fresh[method] = [(c, medians[i]) for c, i in zip(points, incumbents)]
        return traces, fresh

    # -- contexts the model never saw ------------------------------------------------
    def held_out_contexts(self) -> list[tuple]:
        """The library's contexts (:func:`dcgait.factor_graph.context_key`) that
        :meth:`leave_one_context_out` holds out, in library order."""
        keys = list(dict.fromkeys(context_key(ex) for ex in self.library))
        n = self.config.held_out_contexts
        return keys if n is None else keys[:n]

    def _without(self, key: tuple) -> tuple[list[Example], list[Example], FactorGraph]:
        """The context's examples, the rest of the library, and the model retrained on it."""
        held = [ex for ex in self.library if context_key(ex) == key]
        rest = [ex for ex in self.library if context_key(ex) != key]
        model, _ = train(FactorGraph(self.spec), LabelledSet.from_library(
            rest, self.spec, self.discretization), self.train_config, seed=0)
        return held, rest, model

    def leave_one_context_out(self, key: tuple) -> list[dict]:
        """Every example of one context removed, the model retrained on the rest; its gaits
        for that context against the rest's retrieval and context-free gaits and random
        sampling, each chosen on the protocol's rollouts and judged on fresh ones, beside the
        held-out GA gait (the reference; chosen by its re-selection median); each row's
        ``spread`` is :func:`level_spread` of its method's candidates. The first
        candidate of each proposer (:data:`HELD_OUT_FIRST`) is judged on the fresh rollouts
        too, without any choosing: what one query gives a robot.

        Returns rows as :meth:`figure`'s, ``robot`` the held-out robot's name.
        """
        held, rest, model = self._without(key)
        robot, height, n = held[0].morphology, held[0].obstacle_height, self.config.candidates
        generator = self.plan.held_out_context_generator()
        levels, _ = beam_search(marginal_table(rest, self.discretization), n)
        gaits = torch.stack([ex.params_tensor() for ex in rest])
        proposals = {
            "ga": max(held, key=lambda ex: ex.reward).params_tensor()[None],
            "random": random_params(n, generator, symmetric=True, low=self.random_low,
                                    high=self.random_high),
            "graphical_model": infer_beams(model, self.spec, self.discretization, robot, height,
                                           width=n)[1],
            "retrieval": retrieve(rest, self.spec, robot, height, n),
            "context_free": self.discretization.to_values(levels).double(),
            "graphical_model_modes": rank_gaits(
                model, self.spec, self.discretization, gaits, robot, height, n=n)[0],
            "graphical_model_gaits": rank_gaits(
                model, self.spec, self.discretization, gaits, robot, height, n=n,
                snap=False)[0],
            "graphical_model_refined": refine_gaits(
                model, self.spec, self.discretization, gaits, robot, height, n=n)[0]}
        rows = []
        for method, params in proposals.items():
            spread = level_spread(self.discretization.to_levels(params))
            rows += [r | {"spread": spread}
                     for r in self._judge(method, robot.name, robot, height, params)]
            if method in HELD_OUT_FIRST:
                rows += [r | {"spread": None} for r in self._judge(
                    HELD_OUT_FIRST[method], robot.name, robot, height, params[:1],
                    choose=False)]
        return rows

    def library_ceiling(self, key: tuple) -> list[dict]:
        """What any choice among the library's own gaits can reach on a held-out context.

        The context's examples are removed as in :meth:`leave_one_context_out`, and every gait
        of the rest is rolled out on the protocol's seeds and on the fresh ones (the held-out
        GA gait on the fresh ones beside them), so that retrieval, the retrained model's
        ranking of the gaits as built (the variant the validation contexts chose) and the
        choice among all of them are answered by the same rollouts (:func:`ceiling_choices`).

        Returns one row per rollout: ``robot``, ``height``, ``candidate`` (the gait's index
        in the rest, -1 for the held-out GA gait), ``phase``, ``seed``, ``reward``, and per
        method of :data:`CEILING_RANKERS` the gait's place among its candidates (-1: not one).
        """
        held, rest, model = self._without(key)
        robot, height, n = held[0].morphology, held[0].obstacle_height, self.config.candidates
        gaits = torch.stack([ex.params_tensor() for ex in rest])
        proposed = {"retrieval": retrieve(rest, self.spec, robot, height, n),
                    "graphical_model_gaits": rank_gaits(model, self.spec, self.discretization,
                                                        gaits, robot, height, n=n,
                                                        snap=False)[0]}
        places = {m: [int((gaits == p).all(1).nonzero()[0, 0]) for p in params]
                  for m, params in proposed.items()}
        ga = max(held, key=lambda ex: ex.reward).params_tensor()[None]
        every = list(range(len(gaits)))
        rows = []
        for candidates, indices, phase, seeds in (
                (gaits, every, "protocol", self.seeds), (gaits, every, "fresh", self.fresh_seeds),
                (ga, [-1], "fresh", self.fresh_seeds)):
            results, _ = verify(candidates, robot, self.world(height), self.evaluator, seeds)
            for index, rs in zip(indices, results, strict=True):
                rows += [{"robot": robot.name, "height": height, "candidate": index,
                          "phase": phase, "seed": r.seed, "reward": r.reward,
                          **{m: places[m].index(index) if index in places[m] else -1
                             for m in CEILING_RANKERS}} for r in rs]
        return rows

    # -- which library gait transfers ---------------------------------------------------
    def cross_evaluation(self, progress: bool = True) -> tuple[CrossEvaluation, list[dict]]:
        """Every library gait rolled out in every library context (robot and height, library
        order) on the transfer seeds, which no choice or report uses.

        Returns:
            the :class:`~dcgait.transfer.CrossEvaluation` of their medians, and one row per
            rollout: ``gait`` (library index), ``robot``, ``height``, ``seed``, ``reward``.
        """
        contexts = list(dict.fromkeys((ex.morphology.name, ex.obstacle_height)
                                      for ex in self.library))
        robots = {ex.morphology.name: ex.morphology for ex in self.library}
        seeds = self.plan.transfer(self.config.transfer_rollouts or self.config.rollouts)
        medians, rows = [], []
        for name, height in tqdm(contexts, desc="cross-evaluation", disable=not progress):
            results, _ = verify(self.gaits, robots[name], self.world(height), self.evaluator, seeds)
            medians.append([median_reward(rs) for rs in results])
            rows += [{"gait": g, "robot": name, "height": height, "seed": r.seed,
                      "reward": r.reward} for g, rs in enumerate(results) for r in rs]
        cross = CrossEvaluation(tuple(robots[n] for n, _ in contexts),
                                torch.tensor([h for _, h in contexts], dtype=torch.float64),
                                torch.tensor(medians, dtype=torch.float64).T)
        return cross, rows

    def transfer_designs(self) -> list[tuple[float, float, int]]:
        """Every ``(height_scale, length_scale, candidates)`` of the config, in grid order."""
        c = self.config
        return [(h, s, k) for h in c.transfer_height_scales for s in c.transfer_length_scales
                for k in c.transfer_candidates]

    def transfer_ranking(self, cross: CrossEvaluation, key: tuple, height_scale: float,
                         length_scale: float) -> list[int]:
        """For held-out context ``key``: the rest of the library's gaits (their indices in
        the rest, as :meth:`library_ceiling`'s ``candidate``) by the reward the transfer
        regression predicts from every other context, best first."""
        left_out = [context_key(ex) == key for ex in self.library]
        held = self.library[left_out.index(True)]
        rest = [i for i, out in enumerate(left_out) if not out]
        return [rest.index(g) for g in self._transfer_order(
            cross, held.morphology, held.obstacle_height, height_scale, length_scale, left_out)]

    def _transfer_order(self, cross: CrossEvaluation, robot: Morphology, height: float,
                        height_scale: float, length_scale: float, left_out: list[bool]
                        ) -> list[int]:
        """The library indices of the examples not ``left_out``, by the transfer ranker's
        predicted reward, best first; contexts that only left-out examples were learned for
        are left out of the regression too."""
        rest = {(ex.morphology.name, ex.obstacle_height)
                for ex, out in zip(self.library, left_out) if not out}
        gone = {(ex.morphology.name, ex.obstacle_height)
                for ex, out in zip(self.library, left_out) if out} - rest
        return cross.rank(robot, height, height_scale, length_scale,
                          torch.tensor([c not in gone for c in cross.contexts]),
                          [i for i, out in enumerate(left_out) if not out])

    def transfer_cells(self, kind: str) -> list[tuple]:
        """The cells of one held-out kind of the transfer study, each ``(robot, height,
        left_out, random, ga)``: which library examples neither the ranker nor a rival may
        use (``left_out``, one bool each), and the random and GA candidates, drawn as the
        study of that kind draws them (so their rollouts are that study's).

        Kinds: ``"context"`` (:meth:`held_out_contexts`, as :meth:`leave_one_context_out`),
        ``"height"`` (every robot of the config at :attr:`ExperimentConfig.lacking_heights`,
        as the ``heights`` stage's Figs. 5-6) and ``"robot"`` (every library robot at
        :attr:`ExperimentConfig.generalization_heights`, as
        :meth:`leave_one_morphology_out`).
        """
        c, n = self.config, self.config.candidates
        bounds = {"low": self.random_low, "high": self.random_high}
        cells = []
        if kind == "context":
            for key in self.held_out_contexts():
                left_out = [context_key(ex) == key for ex in self.library]
                held = [ex for ex, out in zip(self.library, left_out) if out]
                cells.append((held[0].morphology, held[0].obstacle_height, left_out,
                              random_params(n, self.plan.held_out_context_generator(),
                                            symmetric=True, **bounds),
                              max(held, key=lambda ex: ex.reward).params_tensor()[None]))
        elif kind == "height":
            for name in c.robots:
                robot = Morphology.preset(name)
                for h_index, height in enumerate(c.lacking_heights):
                    generator = self.plan.cell_generator(h_index, c.methods().index("random"))
                    cells.append((robot, height, [False] * len(self.library),
                                  random_params(n, generator, symmetric=True, **bounds),
                                  self.ga_gait(robot, height).params_tensor()[None]))
        elif kind == "robot":
            robots = {ex.morphology.name: ex.morphology for ex in self.library}
            for name in sorted(robots):
                for h_index, height in enumerate(c.generalization_heights):
                    cells.append((robots[name], height,
                                  [ex.morphology.name == name for ex in self.library],
                                  random_params(n, self.plan.held_out_robot_generator(h_index),
                                                **bounds),
                                  self.ga_gait(robots[name], height).params_tensor()[None]))
        else:
            raise ValueError(f"transfer kind={kind!r}: use context, height or robot")
        return cells

    def transfer_cell(self, cross: CrossEvaluation, design: tuple[float, float, int],
                      robot: Morphology, height: float, left_out: list[bool],
                      random: torch.Tensor, ga: torch.Tensor) -> list[dict]:
        """The transfer ranker's top gaits (``design``'s) beside random, retrieval, the
        context-free model, the GA gait and it on the grid, for one cell of
        :meth:`transfer_cells`: each chosen on the protocol's rollouts and judged on fresh
        ones (rows as :meth:`figure`'s). Neither the ranker nor retrieval nor the
        context-free model sees a ``left_out`` example, nor the ranker a context that only
        left-out examples were learned for."""
        height_scale, length_scale, top = design
        n = self.config.candidates
        rest = [ex for ex, out in zip(self.library, left_out) if not out]
        order = self._transfer_order(cross, robot, height, height_scale, length_scale,
                                     left_out)
        levels, _ = beam_search(marginal_table(rest, self.discretization), n)
        proposals = {"transfer": self.gaits[order[:top]], "random": random,
                     "retrieval": retrieve(rest, self.spec, robot, height, n),
                     "context_free": self.discretization.to_values(levels).double(),
                     "ga": ga, "ga_snapped": self.discretization.snap(ga[0])[None]}
        rows = []
        for method, params in proposals.items():
            rows += self._judge(method, robot.name, robot, height, params)
        return rows

    def _judge(self, method: str, name: str, robot: Morphology, height: float,
               params: torch.Tensor, screened: bool = False, choose: bool = True,
               ) -> list[dict]:
        """Choose among ``params`` on the protocol's seeds (in two rounds when
        ``screened``), then re-roll the kept one on the fresh seeds; one row per rollout.
        Without ``choose`` the first candidate is kept and only the fresh rollouts run."""
        if not choose:
            results, best = [], 0
        elif screened:
            results, best = screen(params, robot, self.world(height), self.evaluator,
                                   self.screen_seeds, self.seeds, self.config.screen["keep"])
        else:
            results, best = verify(params, robot, self.world(height), self.evaluator,
                                   self.seeds)
        fresh, _ = verify(params[best:best + 1], robot, self.world(height), self.evaluator,
                          self.fresh_seeds)
        rows = []
        for phase, runs in (("protocol", enumerate(results)), ("fresh", [(best, fresh[0])])):
            for c, rs in runs:
                rows += [{"method": method, "robot": name, "height": height, "phase": phase,
                          "candidate": c, "chosen": c == best, "seed": r.seed,
                          "x_dist": r.x_dist, "y_dist": r.y_dist, "reward": r.reward,
                          "fell": r.fell} for r in rs]
        return rows

    # -- generalization --------------------------------------------------------------
    def leave_one_morphology_out(self, robot_name: str) -> list[dict]:
        """Train without ``robot_name``'s examples, infer for it; against random sampling,
        retrieval and the context-free model from the rest of the library, and the robot's
        own GA gait as is and snapped to the grid (the ceiling), each chosen on the protocol's
        rollouts and judged on fresh ones (rows as :meth:`figure`'s)."""
        rest = [ex for ex in self.library if ex.morphology.name != robot_name]
        held = [ex for ex in self.library if ex.morphology.name == robot_name]
        if not held or not rest:
            return []
        model, _ = train(FactorGraph(self.spec), LabelledSet.from_library(
            rest, self.spec, self.discretization), self.train_config, seed=0)
        robot = held[0].morphology
        levels, _ = beam_search(marginal_table(rest, self.discretization), self.config.candidates)
        context_free = self.discretization.to_values(levels).double()
        rows = []
        for h_index, height in enumerate(self.config.generalization_heights):
            generator = self.plan.held_out_robot_generator(h_index)
            proposals = {
                "graphical_model": infer_beams(model, self.spec, self.discretization, robot,
                                               height, width=self.config.candidates)[1],
                "random": random_params(self.config.candidates, generator,
                                        low=self.random_low, high=self.random_high),
                "retrieval": retrieve(rest, self.spec, robot, height, self.config.candidates),
                "context_free": context_free}
            gait = self.ga_gait(robot, height).params_tensor()
            proposals["ga"] = gait[None]
            proposals["ga_snapped"] = self.discretization.snap(gait)[None]
            for method, params in proposals.items():
                rows += self._judge(method, robot_name, robot, height, params)
        return rows


class Recorded:
    """A fitness that keeps every candidate it scores, in order (for incumbents)."""

    def __init__(self, fitness: RolloutFitness) -> None:
        self.fitness, self.seeds = fitness, fitness.seeds
        self._params: list[torch.Tensor] = []
        self._scores: list[torch.Tensor] = []

    def __call__(self, params: torch.Tensor) -> torch.Tensor:
        scores = self.fitness(params)
        self._params.append(params.detach().clone())
        self._scores.append(torch.as_tensor(scores, dtype=torch.float64))
        return scores

    def candidates(self, budget: int) -> tuple[torch.Tensor, torch.Tensor]:
        """The first ``budget`` candidates (``n x 48``) and their scores (``n``)."""
        return torch.cat(self._params)[:budget], torch.cat(self._scores)[:budget]


#: candidates after which the efficiency study re-rolls each method's incumbent on fresh seeds
EFFICIENCY_POINTS = (4, 8, 16, 32)
EFFICIENCY_METHODS = ("graphical_model", "context_free", "random", "cma_es", "ga_scratch",
                      "retrieval")


def _in_phase(row: dict, phase: str | None) -> bool:
    return phase is None or row.get("phase") == phase


def paired_tests(rows: list[dict], method: str, baselines: tuple[str, ...],
                 phase: str | None = "fresh") -> list[dict]:
    """Per (robot, height) cell, ``method``'s kept gait against each baseline's on the same
    seeds: the effect (mean paired difference, :mod:`dcgait.studies.effects`) with its
    bootstrap CI and MDE, and scipy's Wilcoxon signed-rank test (two-sided), Holm-corrected
    across the cells of each baseline (statsmodels). A cell counts as a win only with
    ``holm_p < 0.05`` and a positive effect.
    """
    from statsmodels.stats.multitest import multipletests

    kept: dict[tuple, dict[int, float]] = {}
    for r in rows:
        if r["chosen"] and _in_phase(r, phase):
            kept.setdefault((r["robot"], r["height"], r["method"]), {})[r["seed"]] = r["reward"]
    out = []
    for baseline in baselines:
        cells = sorted({(robot, h) for robot, h, m in kept if m == method
                        and (robot, h, baseline) in kept})
        tests = []
        for robot, height in cells:
            ours, theirs = kept[(robot, height, method)], kept[(robot, height, baseline)]
            seeds = sorted(set(ours) & set(theirs))
            e = effect([ours[s] - theirs[s] for s in seeds])
            tests.append({"robot": robot, "height": height, "method": method,
                          "baseline": baseline, "effect": e.mean, "ci_low": e.low,
                          "ci_high": e.high, "mde": e.mde, "p": e.p, "n": e.n})
        if tests:
            holm = multipletests([t["p"] for t in tests], method="holm")[1]
            for t, q in zip(tests, holm):
                t["holm_p"] = float(q)
                t["win"] = bool(q < 0.05 and t["effect"] > 0)
                t["loss"] = bool(q < 0.05 and t["effect"] < 0)
        out += tests
    return out


def resolution(rollouts: int, cells: int) -> str:
    """What the paired tests can resolve: the smallest two-sided Wilcoxon p of ``rollouts``
    pairs against the first Holm threshold over ``cells``."""
    smallest, needed = 2.0 / 2 ** rollouts, 0.05 / cells
    verdict = "can" if smallest < needed else "cannot"
    return (f"With {rollouts} paired rollouts the smallest two-sided Wilcoxon p is "
            f"{smallest:.4f}; Holm over {cells} cells needs p < {needed:.4f} for a first win, so "
            f"this protocol {verdict} declare a significant win in any cell.")


def running_best(scores: torch.Tensor) -> list[float]:
    """The best score so far after each candidate."""
    return torch.cummax(torch.as_tensor(scores, dtype=torch.float64), 0).values.tolist()


def gm_proposals(model: FactorGraph, discretization: Discretization, robot: Morphology,
                 height: float, budget: int, width: int, generator: torch.Generator,
                 ) -> torch.Tensor:
    """``budget x 48`` candidates from the graphical model: its ``width`` beams, then draws
    from its per-parameter distributions (:func:`dcgait.search.infer_candidates`)."""
    return infer_candidates(model, model.spec, discretization, robot, height, "walk", width,
                            budget, generator)[1][:budget]


def ga_trace(fitness: RolloutFitness, budget: int, seed: int, population: int) -> list[float]:
    """Best fitness so far after each of ``budget`` candidates of the GA from scratch."""
    ga = GAConfig(population=population, generations=max(0, budget // population - 1),
                  offspring=population // 2, tournament=min(3, population),
                  rollouts=len(fitness.seeds), include_tripod=False)
    recorded = Recorded(fitness)
    SteadyStateGA(recorded, ga, seed=seed).run(progress=False)
    return running_best(recorded.candidates(budget)[1])


def cma_trace(fitness, budget: int, seed: int, popsize: int = 8) -> list[float]:
    """Best fitness so far after each of ``budget`` candidates of CMA-ES (``cma``) from the
    middle of the ranges, in coordinates normalized to [0, 1]."""
    import cma

    lo, hi = (b.numpy() for b in param_bounds())
    es = cma.CMAEvolutionStrategy(np.full(NUM_PARAMS, 0.5), 0.3, {
        "bounds": [0, 1], "popsize": popsize, "seed": seed % (2**31 - 1) + 1, "verbose": -9})
    recorded, evaluated = Recorded(fitness), 0
    while evaluated < budget:
        x = np.array(es.ask())
        scores = recorded(torch.from_numpy(lo + x * (hi - lo)))
        evaluated += len(scores)
        es.tell(list(x), (-scores.numpy()).tolist())
    return running_best(recorded.candidates(budget)[1])


def rollouts_to_reach(trace: list[float], target: float, rollouts_per_candidate: int) -> int | None:
    """Rollouts spent before the running best first reaches ``target`` (None: never)."""
    for i, best in enumerate(trace):
        if best >= target:
            return (i + 1) * rollouts_per_candidate
    return None


# -- statistics and plots ----------------------------------------------------------------


def summarize(rows: list[dict], resamples: int = 2000, seed: int = 0,
              phase: str | None = None) -> list[dict]:
    """Median and 95 % bootstrap CI (scipy) of the kept candidate's rewards per cell, on the
    ``phase`` rollouts only when given (``fresh``: seeds no selection saw; ``protocol``: the
    choosing ones)."""
    from scipy.stats import bootstrap

    cells: dict[tuple, list[float]] = {}
    for r in rows:
        if r["chosen"] and _in_phase(r, phase):
            cells.setdefault((r["robot"], r["method"], r["height"]), []).append(r["reward"])
    out = []
    for (robot, method, height), rewards in sorted(cells.items()):
        values = np.asarray(rewards)
        if np.ptp(values) > 0:
            ci = bootstrap((values,), np.median, confidence_level=0.95, n_resamples=resamples,
                           method="percentile", random_state=seed).confidence_interval
            low, high = float(ci.low), float(ci.high)
        else:
            low = high = float(values[0])
        out.append({"robot": robot, "method": method, "height": height,
                    "median": float(np.median(values)), "ci_low": low, "ci_high": high,
                    "n": len(values)})
    return out


def anova(rows: list[dict], robot: str, methods: tuple[str, ...] = METHODS,
          phase: str | None = None):
    """Two-way ANOVA (type II) of reward on method x height with interaction (statsmodels),
    over ``methods`` (default the paper's four), on the kept gaits' ``phase`` rollouts."""
    import pandas as pd
    import statsmodels.api as sm
    from statsmodels.formula.api import ols

    frame = pd.DataFrame([r for r in rows if r["chosen"] and r["robot"] == robot
                          and r["method"] in methods
                          and _in_phase(r, phase)])
    fit = ols("reward ~ C(method) * C(height)", data=frame).fit()
    return sm.stats.anova_lm(fit, typ=2)


def plot_figure(summary: list[dict], robot: str, path: Path) -> Path:
    """Figs. 5–6: median reward with 95 % CI per method at each obstacle height; the paper's
    four methods on the left, the model against the library's own answers on the right.
    Heights sit at even spacing (their values on the ticks), methods side by side."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    mine = [s for s in summary if s["robot"] == robot]
    heights = sorted({s["height"] for s in mine})
    every = METHODS + SCREENED_METHODS + BASELINES
    colors = {m: plt.get_cmap("tab10")(i % 10) for i, m in enumerate(every)}
    panels = [("the paper's methods", METHODS),
              ("against the library's own answers",
               ("graphical_model",) + SCREENED_METHODS[:1] + BASELINES + ("ga",))]
    panels = [(title, [m for m in methods if any(s["method"] == m for s in mine)])
              for title, methods in panels]
    panels = [(title, methods) for title, methods in panels if methods]
    fig, axes = plt.subplots(1, len(panels), figsize=(6.0 * len(panels), 4.2), sharey=True,
                             squeeze=False)
    for ax, (title, methods) in zip(axes[0], panels):
        spread = 0.7 / max(1, len(methods))
        for k, method in enumerate(methods):
            cells = {c["height"]: c for c in mine if c["method"] == method}
            x = np.array([i for i, h in enumerate(heights) if h in cells], dtype=float)
            x += (k - (len(methods) - 1) / 2) * spread
            c = [cells[h] for h in heights if h in cells]
            med = np.array([v["median"] for v in c])
            err = np.array([[v["median"] - v["ci_low"] for v in c],
                            [v["ci_high"] - v["median"] for v in c]])
            ax.errorbar(x, med, yerr=err, marker="o", ms=4, capsize=2, ls="none",
                        label=LABELS[method], color=colors[method])
        ax.set_xticks(range(len(heights)), [f"{h:.3f}" for h in heights])
        ax.set_xlim(-0.6, len(heights) - 0.4)
        ax.set_xlabel("obstacle height (m)")
        ax.set_title(title, fontsize=10)
        ax.axhline(0, color="grey", lw=0.5)
        ax.legend(fontsize=7, loc="best")
    axes[0, 0].set_ylabel("reward (eq. 4) of the kept gait, fresh rollouts")
    fig.suptitle(f"{robot} hexapod: median with 95 % bootstrap CI", fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_efficiency(traces: dict, targets: dict, rollouts_per_candidate: int,
                    path: Path, fresh: dict | None = None, target_label: str = "target",
                    ) -> Path:
    """Best median reward so far against rollouts spent, one panel per (robot, height), the
    panel's target (``targets[key]``) dashed; with
    ``fresh`` (``{key: {method: [(candidates, median), ...]}}``) the incumbents' fresh-seed
    medians as markers in the line's colour."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import FuncFormatter

    keys = sorted(traces)
    cols = min(3, len(keys))
    rows = math.ceil(len(keys) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.2 * rows), squeeze=False)
    for ax, key in zip(axes.flat, keys):
        for method, trace in traces[key].items():
            x = rollouts_per_candidate * (np.arange(len(trace)) + 1)
            line, = ax.plot(x, trace, label=method)
            if fresh and method in fresh.get(key, {}):
                points = np.array(fresh[key][method], dtype=float)
                ax.plot(points[:, 0] * rollouts_per_candidate, points[:, 1], "o", ms=4,
                        color=line.get_color())
        ax.axhline(targets[key], color="k", ls="--", lw=0.8, label=target_label)
        ax.set_title(f"{key[0]}, {key[1]:.3f} m", fontsize=9)
        ax.set_xscale("log")
        ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        ax.xaxis.set_minor_formatter(FuncFormatter(
            lambda v, _: f"{v:g}" if f"{v:g}"[0] in "25" else ""))  # 2, 5, 20, 50 only
        ax.tick_params(axis="x", which="minor", labelsize=7)
        ax.set_xlabel("rollouts")
        ax.set_ylabel("best median reward")
    axes.flat[0].legend(fontsize=7, title="lines: choosing rollouts\ndots: fresh rollouts"
                        if fresh else None, title_fontsize=6)
    for ax in list(axes.flat)[len(keys):]:
        ax.set_visible(False)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def median_of(rows: list[dict], phase: str | None = None, **match) -> float:
    """Median reward of the kept gait's rollouts (of ``phase`` only, when given) in the rows
    matching ``match``."""
    values = [r["reward"] for r in rows if r["chosen"] and _in_phase(r, phase)
              and all(r[k] == v for k, v in match.items())]
    return float(statistics.median(values)) if values else float("nan")


# -- the report ---------------------------------------------------------------------------

#: the rivals of the model on robots it never saw (:meth:`Experiment.leave_one_morphology_out`)
GENERALIZATION_RIVALS = ("random", "retrieval", "context_free", "ga_snapped", "ga")


def report(config: ExperimentConfig, rows: list[dict], summary: list[dict], tests: list[dict],
           efficiency_rows: list[dict], generalization: list[dict],
           generalization_tests: list[dict]) -> list[str]:
    """The report's sections on Figs. 5-6, the paired tests, sample efficiency and unseen
    robots (markdown lines), from the study's rows and tests."""
    methods, plan = config.methods(), SeedPlan(config.seed)
    lines = ["## Figs. 5-6: median reward of the kept candidate on fresh rollouts (95 % "
             "bootstrap CI)", "",
             f"Each method chooses its gait on the protocol's {config.rollouts} rollouts (seeds "
             f"from {config.seed}); the figures are that gait's "
             f"{config.fresh_rollouts or config.rollouts} rollouts on seeds no choice saw (from "
             f"{plan.fresh(1)[0]}).", ""]
    for robot in config.robots:
        lines += [f"### {robot}", "", "| height (m) | " + " | ".join(
            LABELS[m] for m in methods) + " |", "|---" * (len(methods) + 1) + "|"]
        for height in config.heights:
            cells = {s["method"]: s for s in summary if s["robot"] == robot
                     and s["height"] == height}
            lines.append(f"| {height:.3f} | " + " | ".join(
                f"{cells[m]['median']:.3f} [{cells[m]['ci_low']:.3f}, {cells[m]['ci_high']:.3f}]"
                for m in methods) + " |")
        lines.append("")

    optimism = []
    for m in methods:
        gaps = [median_of(rows, "protocol", robot=robot, height=h, method=m)
                - median_of(rows, "fresh", robot=robot, height=h, method=m)
                for robot in config.robots for h in config.heights]
        optimism.append(f"{LABELS[m]} {sum(gaps) / len(gaps):+.3f}")
    lines += ["Choosing on the judging rollouts is optimistic: mean (protocol median - fresh "
              "median) of the kept gait, " + "; ".join(optimism) + ".", ""]

    lines += ["## What the graphical model adds: paired tests on the fresh rollouts", "",
              "Per cell, the model's kept gait against each rival's on the same seeds "
              "(Wilcoxon signed-rank, two-sided; Holm-corrected across the cells of each "
              "comparison). A win or a loss counts only at Holm p < 0.05.", "",
              "| model | rival | cells | significant wins | significant losses | "
              "effect > 0 |", "|---|---|---|---|---|---|"]
    pairs = list(dict.fromkeys((t["method"], t["baseline"]) for t in tests))
    for method, rival in pairs:
        cells = [t for t in tests if (t["method"], t["baseline"]) == (method, rival)]
        lines.append(f"| {LABELS[method]} | {LABELS[rival]} | {len(cells)} | "
                     f"{sum(t['win'] for t in cells)} | {sum(t['loss'] for t in cells)} | "
                     f"{sum(t['effect'] > 0 for t in cells)} |")
    lines += ["", "Every cell's difference and p-values: `paired_tests.csv`.", "",
              resolution(config.fresh_rollouts or config.rollouts,
                         len(config.robots) * len(config.heights)), ""]

    lines += ["## The paper's claims beside this run (fresh rollouts)", "",
              "Each claim as the effect across heights (mean of the heights' mean paired "
              "differences, 95 % bootstrap CI, MDE) and over every fresh rollout pooled; the "
              "verdict is read from the CI across heights.", ""]
    high = tuple(h for h in config.heights if h >= 0.03)
    claims = (("graphical_model", "random", config.heights, "the model beats random (paper: "
               "only at low heights on the normal robot)"),
              ("ga", "graphical_model", config.heights, "the GA outperforms the model (paper: "
               "yes)"),
              ("ga", "ga_flat", high, "the GA trained with obstacles beats the flat-ground GA "
               "at heights >= 0.03 m (paper: yes)"))
    for robot in config.robots:
        for method, rival, heights, claim in claims:
            found = compare(rows, method, rival, cells=[(robot, h) for h in heights])
            if found is None:
                continue
            a = found.across
            lines.append(f"- **{robot}: {claim}.** Here {LABELS[method]} {a.verdict()} "
                         f"{LABELS[rival]}: across {a.n} heights {a.text()}; over all "
                         f"{found.pooled.n} rollouts {found.pooled.text()}.")
    if config.screen:
        c = config.screen
        lines += ["", f"{LABELS[SCREENED_METHODS[0]]}: {c['candidates']} proposals (the "
                  f"{config.candidates} beams, then draws from the model's distributions; "
                  f"uniform draws for random) on {c['screen_rollouts']} rollout(s) each (seeds "
                  f"from {plan.screen(1)[0]}), the {c['keep']} best also on the "
                  f"{config.rollouts} protocol rollouts: "
                  f"{c['candidates'] * c['screen_rollouts'] + c['keep'] * config.rollouts} "
                  f"rollouts, the paper's methods {config.candidates * config.rollouts}."]
    if config.baselines:
        lines += ["", "Baselines: retrieval = the library gaits of the "
                  f"{config.candidates} nearest contexts (Hamming distance over the model's "
                  "own boolean context features; ties by height, then reward); context-free ="
                  f" the {config.candidates} most likely joint levels under each parameter's "
                  "level frequencies in the library; GA on the grid = the GA gait snapped to "
                  "the 21 levels (what any model on this grid can at best propose)."]
    lines += ["", "ANOVA (reward ~ method x height, type II, fresh rollouts) per robot over the "
              "paper's four methods: `anova_<robot>.txt`; the paper reports both factors and "
              "their interaction significant (p < 0.01). Over the graphical model and random "
              "alone: `anova_gm_random_<robot>.txt`."]
    if efficiency_rows:
        lines += [
            "", "## Sample efficiency (rollouts to reach 90 % of the GA-in-environment reward)",
            "", "Every method's best candidate so far is judged on the "
            f"{config.efficiency_rollouts} rollouts that "
            "chose it (optimistic: the best of many on few rollouts) and, at "
            f"{', '.join(str(c) for c in EFFICIENCY_POINTS)} candidates and the whole budget,"
            " re-rolled on the fresh seeds (`efficiency_fresh.csv`, the dots in "
            "`efficiency.png`); the GA reward is the library gait's fresh median, GA on the "
            "grid the same gait snapped to the 21 levels (fresh median).", "",
            "| robot | height | method | best (choosing rollouts) | best, fresh | GA reward | "
            "GA on the grid | rollouts to 90 % (choosing) | rollouts to 90 % (fresh) |",
            "|---|---|---|---|---|---|---|---|---|"]
    for r in efficiency_rows:
        need, fresh_need = (r[k] if r[k] is not None else "not reached"
                            for k in ("rollouts_to_90pct", "fresh_rollouts_to_90pct"))
        snapped = "–" if r.get("ga_snapped_reward") is None else f"{r['ga_snapped_reward']:.3f}"
        lines.append(f"| {r['robot']} | {r['height']:.3f} | {r['method']} | {r['best']:.3f} | "
                     f"{r['fresh_best']:.3f} | {r['ga_reward']:.3f} | {snapped} | {need} | "
                     f"{fresh_need} |")
    if generalization:
        p = {(t["robot"], t["height"], t["baseline"]): t for t in generalization_tests}
        lines += ["", "## Generalization: leave one morphology out", "",
                  "The model retrained without any example of the robot; its beams, random "
                  "sampling, retrieval and the context-free model (both from the rest of the "
                  "library) each chosen on the protocol's rollouts, and the robot's own GA gait "
                  "(the library's, or learned for the height it lacks) on the grid and as is; "
                  "medians of the kept gait on fresh rollouts, p: the model against that rival "
                  "(Wilcoxon by seed, Holm across cells).", "",
                  "| held-out robot | height | graphical model | "
                  + " | ".join(LABELS[m] for m in GENERALIZATION_RIVALS) + " | "
                  + " | ".join(f"p vs {m}" for m in GENERALIZATION_RIVALS) + " |",
                  "|---|---|---" + "|---" * 2 * len(GENERALIZATION_RIVALS) + "|"]
        for robot, height in sorted({(g["robot"], g["height"]) for g in generalization}):
            medians = [median_of(generalization, "fresh", robot=robot, height=height, method=m)
                       for m in ("graphical_model", *GENERALIZATION_RIVALS)]
            ps = [p.get((robot, height, m)) for m in GENERALIZATION_RIVALS]
            lines.append(f"| {robot} | {height:.3f} | " + " | ".join(f"{v:.3f}" for v in medians)
                         + " | " + " | ".join(f"{t['holm_p']:.3g}" if t else "–" for t in ps)
                         + " |")
        lines.append("")
        for rival in GENERALIZATION_RIVALS:
            mine = [t for t in generalization_tests if t["baseline"] == rival]
            lines.append(f"- **unseen robots, graphical model vs {LABELS[rival]}**: significant "
                         f"wins in {sum(t['win'] for t in mine)} of {len(mine)} cells, losses "
                         f"in {sum(t['loss'] for t in mine)}, a positive effect in "
                         f"{sum(t['effect'] > 0 for t in mine)}.")
    figures = [f"fig{5 + k}_{robot}.png" for k, robot in enumerate(config.robots)]
    figures += ["efficiency.png"] if efficiency_rows else []
    lines += ["", "Figures: " + ", ".join(f"`{f}`" for f in figures + [
        "filmstrip.png", "limit_cycles.png"]) + ".", ""]
    return lines


#: per proposer family of the leave-one-context-out study: the model's variants, the rivals
HELD_OUT_FAMILIES = {
    "choosing among 8": (HELD_OUT_VARIANTS, ("retrieval", "context_free", "random", "ga")),
    "one query, no rollouts": (tuple(HELD_OUT_FIRST[m] for m in HELD_OUT_VARIANTS),
                               ("retrieval_first", "context_free_first", "ga")),
}


def held_out_tests(rows: list[dict]) -> list[dict]:
    """Every model variant against its family's rivals, Holm across the cells of each split
    (validation, test) separately; each test dict gets its ``split``."""
    tests = []
    for split in ("validation", "test"):
        mine = [r for r in rows if r["split"] == split]
        for variants, rivals in HELD_OUT_FAMILIES.values():
            for variant in variants:
                tests += [t | {"split": split} for t in paired_tests(mine, variant, rivals)]
    return tests


def level_spread(levels: torch.Tensor) -> float | None:
    """How different a method's candidates are: the mean, over pairs of the ``n x 48``
    candidates, of the number of parameters on different levels (None for one candidate)."""
    n = levels.shape[0]
    if n < 2:
        return None
    differ = (levels.unsqueeze(0) != levels.unsqueeze(1)).sum(-1).double()
    return float(differ.sum() / (n * (n - 1)))


#: the methods whose candidates :meth:`Experiment.library_ceiling` records, in their order
CEILING_RANKERS = ("retrieval", "graphical_model_gaits")
#: what :func:`ceiling_choices` keeps per held-out context
CEILING_METHODS = ("ga", "best_gait_fresh", "every_gait", "graphical_model_gaits", "retrieval")
CEILING_LABELS = {"ga": LABELS["ga"],
                  "best_gait_fresh": "the library's best gait on the judging rollouts "
                                     "(optimistic)",
                  "every_gait": "every library gait, chosen on the protocol's rollouts",
                  "graphical_model_gaits": LABELS["graphical_model_gaits"],
                  "retrieval": LABELS["retrieval"]}


def ceiling_choices(rows: list[dict]) -> list[dict]:
    """:meth:`Experiment.library_ceiling`'s rollouts as each method's kept gait: its fresh
    rollouts, rows as :meth:`Experiment.figure`'s (``chosen`` true, ``phase`` "fresh").

    Retrieval and the model keep the candidate of highest protocol median, the first among
    equals in their own order (:func:`~dcgait.verify.verify`'s rule); ``every_gait`` the same
    among all of the rest's gaits in library order; ``best_gait_fresh`` the gait of highest
    fresh median, chosen on the rollouts it is judged on (an upper bound, optimistic by its
    choice); ``ga`` is the held-out GA gait.
    """
    out = []
    for (robot, height), (cell, runs) in _ceiling_cells(rows).items():
        gaits = sorted({r["candidate"] for r in cell if r["candidate"] >= 0})
        order = {m: sorted({r["candidate"]: r[m] for r in cell if r[m] >= 0}.items(),
                           key=lambda item: item[1]) for m in CEILING_RANKERS}
        kept = {"ga": -1, "best_gait_fresh": _best_median(runs, "fresh", gaits),
                "every_gait": _best_median(runs, "protocol", gaits),
                **{m: _best_median(runs, "protocol", [c for c, _ in order[m]])
                   for m in CEILING_RANKERS}}
        for method, c in kept.items():
            # the kept gait's place among each ranker's candidates (-1: not one of them)
            places = {f"{m}_place": dict(order[m]).get(c, -1) for m in CEILING_RANKERS}
            out += [{"method": method, "robot": robot, "height": height, "phase": "fresh",
                     "candidate": c, "gaits": len(gaits), **places, "chosen": True,
                     "seed": seed, "reward": reward}
                    for seed, reward in runs[("fresh", c)].items()]
    return out


def _ceiling_cells(rows: list[dict]) -> dict[tuple, tuple[list[dict], dict]]:
    """:meth:`Experiment.library_ceiling`'s rows by (robot, height): the cell's rows and its
    rewards by (phase, candidate) and seed."""
    cells: dict[tuple, tuple[list[dict], dict]] = {}
    for r in rows:
        cell, runs = cells.setdefault((r["robot"], r["height"]), ([], {}))
        cell.append(r)
        runs.setdefault((r["phase"], r["candidate"]), {})[r["seed"]] = r["reward"]
    return cells


def transfer_method(design: tuple[float, float, int]) -> str:
    """The method name of one transfer design ``(height_scale, length_scale, candidates)``."""
    return "transfer_h{:g}_l{:g}_k{}".format(*design)


def transfer_choices(rows: list[dict], rankings: dict[tuple, dict[tuple, list[int]]]
                     ) -> list[dict]:
    """Each transfer design's kept gait per held-out context, rows as
    :func:`ceiling_choices`'s: the first ``candidates`` gaits of its ranking, the one of
    highest protocol median kept (the first among equals), judged on its fresh rollouts.

    Args:
        rows: :meth:`Experiment.library_ceiling`'s.
        rankings: design to (robot, height) to the gaits' ``candidate`` indices, best first
            (:meth:`Experiment.transfer_ranking`).
    """
    cells = _ceiling_cells(rows)
    out = []
    for design, ranking in rankings.items():
        for (robot, height), order in ranking.items():
            runs = cells[(robot, height)][1]
            c = _best_median(runs, "protocol", order[:design[2]])
            out += [{"method": transfer_method(design), "robot": robot, "height": height,
                     "phase": "fresh", "candidate": c, "chosen": True, "seed": seed,
                     "reward": reward} for seed, reward in runs[("fresh", c)].items()]
    return out


def choose_transfer(rows: list[dict], designs: list[tuple], split: dict[tuple, str]
                    ) -> tuple[tuple, dict[tuple, float]]:
    """The design of highest mean fresh median less retrieval's over the validation contexts
    (the first among equals; the first design when there are none), and every design's mean
    there.

    Args:
        rows: :func:`ceiling_choices`'s and :func:`transfer_choices`'s together.
    """
    validation = sorted({(r["robot"], r["height"]) for r in rows
                         if split[(r["robot"], r["height"])] == "validation"})
    gaps = {d: _mean_gap(rows, validation, transfer_method(d)) for d in designs}
    if not validation:  # a smoke run: nothing to choose on
        return designs[0], gaps
    return max(designs, key=lambda d: gaps[d]), gaps


#: the held-out kinds of the transfer study (:meth:`Experiment.transfer_cells`), as the
#: report names them
TRANSFER_KINDS = {"context": "contexts held out one at a time",
                  "height": "heights the library lacks",
                  "robot": "robots the library lacks (leave one morphology out)"}
#: the transfer ranker's rivals (:meth:`Experiment.transfer_cell`)
TRANSFER_RIVALS = ("retrieval", "random", "context_free", "ga", "ga_snapped")


def transfer_tests(judged: dict[str, list[dict]], split: dict[tuple, str]) -> list[dict]:
    """:func:`paired_tests` of the transfer ranker against each of :data:`TRANSFER_RIVALS`
    per held-out kind, Holm over the cells of each split (held-out contexts: validation and
    test; the other kinds are all test); each test gets ``held_out`` (the kind) and
    ``split``.

    Args:
        judged: kind to :meth:`Experiment.transfer_cell`'s rows of its cells.
        split: (robot, height) of each held-out context to "validation" or "test".
    """
    tests = []
    for kind, rows in judged.items():
        parts = ("validation", "test") if kind == "context" else ("test",)
        for part in parts:
            mine = [r for r in rows if kind != "context"
                    or split[(r["robot"], r["height"])] == part]
            tests += [t | {"held_out": kind, "split": part}
                      for t in paired_tests(mine, "transfer", TRANSFER_RIVALS)]
    return tests


def transfer_report(rows: list[dict], split: dict[tuple, str], chosen: tuple,
                    gaps: dict[tuple, float], judged: dict[str, list[dict]],
                    tests: list[dict]) -> list[str]:
    """The transfer ranker: every design's validation figure, then the chosen one cell by
    cell against its rivals on each held-out kind.

    Args:
        rows: :func:`ceiling_choices`'s and :func:`transfer_choices`'s together (the
            designs' validation figures).
        chosen, gaps: :func:`choose_transfer`'s.
        judged, tests: :func:`transfer_tests`'s arguments and result.
    """
    validation = sorted({(r["robot"], r["height"]) for r in rows
                         if split[(r["robot"], r["height"])] == "validation"})
    lines = ["## Which library gait transfers: the transfer ranker", "",
             "Every library gait was also rolled out in every library context on seeds of "
             "their own (the cross-evaluation, `transfer_rollouts.csv`). For a held-out context "
             "the transfer ranker predicts each remaining gait's reward as the mean of its "
             "medians in the other contexts, weighted by a softmax of minus the distance "
             "|Δ height| / height scale + Σ |Δ link length| / length scale, and the protocol's "
             "rollouts choose among its top gaits. Each design's mean over the "
             f"{len(validation)} validation contexts of its fresh median less retrieval's "
             "(from the rollouts above, so no new rollouts); the highest is chosen:", "",
             "| height scale (m) | length scale (m) | top gaits | validation: mean less "
             "retrieval |", "|---|---|---|---|"]
    lines += [f"| {h:g} | {s:g} | {k} | {gaps[(h, s, k)]:+.3f}"
              + (" (chosen)" if (h, s, k) == chosen else "") + " |" for h, s, k in gaps]
    by = {(t["held_out"], t["robot"], t["height"], t["baseline"]): t for t in tests}
    methods = ("transfer", *TRANSFER_RIVALS)
    bullets = []
    for kind, judged_rows in judged.items():
        cells = sorted({(r["robot"], r["height"]) for r in judged_rows},
                       key=lambda c: (kind == "context" and split[c] != "validation", c))
        part = {c: split[c] if kind == "context" else "test" for c in cells}
        lines += ["", f"The chosen design ({transfer_method(chosen)}) on the "
                  f"{TRANSFER_KINDS[kind]}: fresh-rollout medians; Δ: the effect (mean paired "
                  "difference), p: Wilcoxon, Holm over the cells of each split.", "",
                  "| cell | split | " + " | ".join(LABELS[m] for m in methods)
                  + " | vs retrieval: Δ, p | vs random: Δ, p |",
                  "|---|---" + "|---" * (len(methods) + 2) + "|"]
        for robot, height in cells:
            med = [median_of(judged_rows, "fresh", robot=robot, height=height, method=m)
                   for m in methods]
            vs = [by[(kind, robot, height, b)] for b in ("retrieval", "random")]
            lines.append(f"| {robot} {height:.3f} m | {part[(robot, height)]} | "
                         + " | ".join(f"{m:.3f}" for m in med) + " | "
                         + " | ".join(f"{t['effect']:+.3f}, {t['holm_p']:.3f}"
                                      + _mark(t) for t in vs) + " |")
        for name in dict.fromkeys(part.values()):
            mine = [c for c in cells if part[c] == name]
            against = {b: [by[(kind, r, h, b)] for r, h in mine]
                       for b in ("retrieval", "random")}
            diffs = [t["effect"] for t in against["retrieval"]]
            bullets.append(
                f"- **transfer, {TRANSFER_KINDS[kind].split(' (')[0]}"
                + (f", {name}" if kind == "context" else "") + f"** ({len(mine)} cells): "
                f"against retrieval a positive effect in {sum(d > 0 for d in diffs)}, "
                f"lower in {sum(d < 0 for d in diffs)}, equal in {sum(d == 0 for d in diffs)}"
                f" ({_counts(against['retrieval'])}; mean {np.mean(diffs):+.3f}; across the "
                f"cells, each cell's effect one pair, Wilcoxon p = "
                f"{wilcoxon_p(diffs):.3f}); against random higher in "
                f"{sum(t['effect'] > 0 for t in against['random'])} "
                f"({_counts(against['random'])}).")
    return lines + ["", "Significant (Holm p < 0.05): * a win, † a loss.", "", *bullets, ""]


def _mark(test: dict) -> str:
    return " *" if test["win"] else " †" if test["loss"] else ""


def _counts(tests: list[dict]) -> str:
    return (f"{sum(t['win'] for t in tests)} significant wins, "
            f"{sum(t['loss'] for t in tests)} losses")


def wilcoxon_p(diffs) -> float:
    """Two-sided Wilcoxon signed-rank p of paired differences (scipy; zeros dropped), 1 when
    every difference is 0."""
    from scipy.stats import wilcoxon

    return 1.0 if not np.any(diffs) else float(wilcoxon(diffs).pvalue)


def _best_median(runs: dict[tuple, dict[int, float]], phase: str, candidates: list[int]) -> int:
    """The candidate of highest median reward in ``phase``, the first among equals."""
    medians = [statistics.median(runs[(phase, c)].values()) for c in candidates]
    return candidates[medians.index(max(medians))]


def _mean_gap(rows: list[dict], cells: list[tuple], method: str) -> float:
    """Mean over ``cells`` of ``method``'s fresh median less retrieval's."""
    return float(np.mean([median_of(rows, "fresh", robot=r, height=h, method=method)
                          - median_of(rows, "fresh", robot=r, height=h, method="retrieval")
                          for r, h in cells]))


def ceiling_tests(rows: list[dict]) -> list[dict]:
    """:func:`paired_tests` of the choice among every gait and of the best gait against
    retrieval, on :func:`ceiling_choices`'s rows."""
    return [t for m in ("every_gait", "best_gait_fresh")
            for t in paired_tests(rows, m, ("retrieval",))]


def ceiling_report(rows: list[dict], tests: list[dict], split: dict[tuple, str]) -> list[str]:
    """The library ceiling, cell by cell, and what it says of re-ranking the library.

    Args:
        rows: :func:`ceiling_choices`'s.
        tests: :func:`ceiling_tests`'s.
        split: (robot, height) to "validation" or "test".
    """
    if not rows:
        return []
    cells = sorted({(r["robot"], r["height"]) for r in rows},
                   key=lambda c: (split[c] != "validation", c))
    kept = {(r["robot"], r["height"], r["method"]): r["candidate"] for r in rows}
    place = {(r["robot"], r["height"], m): r[f"{m}_place"] for r in rows
             if r["method"] == "best_gait_fresh" for m in CEILING_RANKERS}
    low, high = min(r["gaits"] for r in rows), max(r["gaits"] for r in rows)
    gaits = str(low) if low == high else f"{low}–{high}"
    tests = {(t["robot"], t["height"], t["method"]): t for t in tests}
    lines = ["## What choosing among the library's own gaits can reach", "",
             "Every gait of the library but the held-out context's, rolled out on that context "
             "on the protocol's and the fresh seeds (the leave-one-context-out setting): "
             "retrieval and the model's ranking (the library's gaits as built, the variant the "
             "validation contexts chose) choose among their candidates on the protocol's "
             f"rollouts, \"every library gait\" among all of them the same way ({gaits} gaits "
             "on the protocol's rollouts each), and the library's best gait on the judging "
             "rollouts bounds what any choice of one of these gaits can reach (chosen on the "
             "rollouts it is judged on, so optimistic). Fresh-rollout medians; p: paired "
             "Wilcoxon against retrieval, Holm over the cells.", "",
             "| context | split | " + " | ".join(CEILING_LABELS[m] for m in CEILING_METHODS)
             + " | p, every gait | p, best gait | retrieval keeps the best gait |",
             "|---|---" + "|---" * (len(CEILING_METHODS) + 3) + "|"]
    for robot, height in cells:
        med = [median_of(rows, "fresh", robot=robot, height=height, method=m)
               for m in CEILING_METHODS]
        p = [tests[(robot, height, m)]["holm_p"] for m in ("every_gait", "best_gait_fresh")]
        same = kept[(robot, height, "retrieval")] == kept[(robot, height, "best_gait_fresh")]
        lines.append(f"| {robot} {height:.3f} m | {split[(robot, height)]} | "
                     + " | ".join(f"{m:.3f}" for m in med) + " | "
                     + " | ".join(f"{q:.3f}" for q in p) + f" | {'yes' if same else 'no'} |")
    lines.append("")
    for part in ("validation", "test"):
        mine = [c for c in cells if split[c] == part]
        if not mine:
            continue
        wins = {m: sum(tests[(r, h, m)]["win"] for r, h in mine)
                for m in ("every_gait", "best_gait_fresh")}
        gap = {m: compare(rows, m, "retrieval", cells=mine).across.mean
               for m in ("best_gait_fresh", "every_gait", "graphical_model_gaits")}
        same = sum(kept[(r, h, "retrieval")] == kept[(r, h, "best_gait_fresh")]
                   for r, h in mine)
        among = {m: sum(place[(r, h, m)] >= 0 for r, h in mine) for m in CEILING_RANKERS}
        lines.append(
            f"- **{part}** ({len(mine)} contexts): the library's best gait is among "
            f"retrieval's candidates in {among['retrieval']} and the model's in "
            f"{among['graphical_model_gaits']}; retrieval keeps it in "
            f"{same}; the gait of best fresh median is above retrieval's by a mean paired "
            f"difference of "
            f"{gap['best_gait_fresh']:+.3f} ({wins['best_gait_fresh']} significant), an "
            f"optimistic bound: it is chosen on the rollouts that judge it (the cross-fitted "
            f"headroom is below). Choosing among every gait on the protocol's rollouts: "
            f"{gap['every_gait']:+.3f} ({wins['every_gait']} significant wins); the model's "
            f"ranking: {gap['graphical_model_gaits']:+.3f}.")
    return lines + [""]


def held_out_report(rows: list[dict], tests: list[dict]) -> list[str]:
    """Leave one context out: the model variant chosen on the validation contexts against
    the library's own answers on the test contexts, cell by cell."""
    if not rows:
        return []
    shown = ("ga", *HELD_OUT_VARIANTS, "retrieval", "context_free", "random",
             *HELD_OUT_FAMILIES["one query, no rollouts"][0], "retrieval_first")
    lines = ["## Contexts the model never saw: leave one context out", "",
             "Every example of one (robot, height) is removed and the model retrained on the "
             "rest; retrieval and the context-free model answer from the same rest. The "
             "contexts are split once (`experiment.split_seed`): the validation contexts "
             "choose which variant of the model is *the* model, the test contexts judge that "
             "choice. Two families: choosing the best of 8 candidates on the protocol's "
             "rollouts, and the first candidate alone (one query, no rollouts). Fresh-rollout "
             "medians of the kept gait; the held-out GA gait is the reference.", "",
             "| context | split | " + " | ".join(LABELS[m] for m in shown) + " |",
             "|---|---" + "|---" * len(shown) + "|"]
    cells = sorted({(r["robot"], r["height"], r["split"]) for r in rows},
                   key=lambda c: (c[2] != "validation", c[0], c[1]))
    for robot, height, split in cells:
        med = [median_of(rows, "fresh", robot=robot, height=height, method=m) for m in shown]
        lines.append(f"| {robot} {height:.3f} m | {split} | "
                     + " | ".join(f"{m:.3f}" for m in med) + " |")
    lines.append("")

    def verdict(variant: str, rival: str, split: str) -> str:
        mine = [t for t in tests if t["method"] == variant and t["baseline"] == rival
                and t["split"] == split]
        if not mine:
            return "no cells"
        return (f"significant wins in {sum(t['win'] for t in mine)} of {len(mine)} cells, "
                f"losses in {sum(t['loss'] for t in mine)}, a positive effect in "
                f"{sum(t['effect'] > 0 for t in mine)} (mean effect "
                f"{np.mean([t['effect'] for t in mine]):+.3f})")

    for family, (variants, rivals) in HELD_OUT_FAMILIES.items():
        retrieval = rivals[0]

        on_validation = {v: float(np.mean([t["effect"] for t in tests
                                           if t["method"] == v and t["baseline"] == retrieval
                                           and t["split"] == "validation"] or [-np.inf]))
                         for v in variants}
        chosen = max(variants, key=on_validation.get)
        lines += [f"**{family.capitalize()}.** On the validation contexts, against "
                  f"{LABELS[retrieval]}: "
                  + "; ".join(f"{LABELS[v]}: {verdict(v, retrieval, 'validation')}"
                              for v in variants)
                  + f". Chosen: **{LABELS[chosen]}**"
                  + ("" if np.isfinite(on_validation[chosen]) else " (no validation cells: "
                     "the first variant)") + ". On the test contexts:", ""]
        lines += [f"- vs {LABELS[rival]}: {verdict(chosen, rival, 'test')}" for rival in rivals]
        lines.append("")
    spread = {m: [float(r["spread"]) for r in rows if r["method"] == m and r["split"] == "test"
                  and r["phase"] == "fresh" and r.get("spread") not in (None, "")]
              for m in HELD_OUT_FAMILIES["choosing among 8"][0]
              + HELD_OUT_FAMILIES["choosing among 8"][1]}
    spread = {m: np.mean(v) for m, v in spread.items() if v}
    if spread:
        lines += ["**How different the candidates are** (what choosing among 8 can find): on "
                  "the test contexts, each method's candidates differ pairwise in a mean of "
                  + ", ".join(f"{v:.1f} ({LABELS[m]})" for m, v in spread.items())
                  + " of the 48 parameters' levels.", ""]
    fresh = len({r["seed"] for r in rows if r["phase"] == "fresh"})
    test_cells = len({(r["robot"], r["height"]) for r in rows if r["split"] == "test"})
    lines += [resolution(fresh, test_cells) + " (Holm runs over the test cells alone.)",
              "", f"{LABELS['graphical_model_modes']}: the training examples' gaits, snapped "
              "to the grid, ranked by the retrained model's log-likelihood for the held-out "
              "context (`dcgait.search.rank_gaits`, a latent gait mode whose beams are whole "
              "gaits); " + LABELS["graphical_model_gaits"] + ": the same ranking, each "
              "candidate the library's gait itself, off the grid (what the grid's snapping "
              "costs a gait is in the Figs. 5-6 columns GA and GA on the grid); "
              + LABELS["graphical_model_refined"] + ": each of those gaits with every parameter "
              "moved to the neighbouring level (one either side) that the retrained model scores "
              "higher for the held-out context, its own value kept where none does "
              "(`dcgait.search.refine_gaits`).", "",
              "Every rollout: `held_out_rollouts.csv`; every test: `held_out_tests.csv`.", ""]
    return lines
