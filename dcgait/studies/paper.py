"""The paper's experiments (Sec. IV–V, Figs. 5–6), and the questions it leaves open.

**Figures 5–6.** For each robot and obstacle height, four ways of choosing a gait, each judged
by ``rollouts`` seeded simulations (eq. 4):

1. ``ga``: the library's GA gait for that robot and height (the best-rewarded one when the
   library has several); heights the library lacks are learned with the library's GA settings
   (seed 0) and cached in a side library, never in the shipped one;
2. ``ga_flat``: the same robot's flat-ground GA gait;
3. ``random``: ``width`` parameter sets uniform in the range the GA's gaits span (per
   parameter, over the whole library), coupling symmetric with a zero diagonal; the one with
   the best median is kept;
4. ``graphical_model``: the ``width`` beams of the factor graph; the best median is kept.

Beyond the paper, with ``config.screen`` set, the same budget of rollouts spent on more
proposals (:func:`dcgait.verify.screen`): ``graphical_model_screened`` (the beams, then draws
from the model's per-parameter distributions) and ``random_screened`` (uniform draws, as
``random``), each judged on ``screen.screen_rollouts`` seeds and the ``screen.keep`` best on
the ``rollouts`` seeds too. The paper's beams differ in a few of 48 levels, so its protocol
judges nearly one gait eight times; the screened rival gets the same budget for choosing.

Every rollout is recorded; the statistics (:mod:`dcgait.studies.stats`) use the kept
candidate's rollouts: medians with 95 % bootstrap confidence intervals (scipy), the effect
against each rival with its CI and MDE, and a two-way ANOVA of reward on method x height with
interaction (statsmodels).

**Sample efficiency.** The best median reward reached against rollouts spent, for sampling
from the graphical model's distribution (its beams first), uniform random sampling, CMA-ES,
the GA from scratch and the library's own gaits nearest context first (retrieval, as many as
the library has); each method's incumbent re-rolled on fresh seeds at a few budgets,
since the best-so-far of many candidates on 2 rollouts is mostly their luck.

**Generalization.** Leave one morphology out: train without any example of one robot, infer
for it, compare with random sampling under the same protocol (chosen on the protocol's
rollouts, judged on fresh ones).

**Which library gait transfers** (:class:`dcgait.studies.ceiling.LibraryCeiling`, on an
:class:`PaperStudy`): every library gait on each held-out context, and every library gait in
every library context on seeds of their own, from which the transfer ranker
(:mod:`dcgait.transfer`) predicts a gait's reward in a context it was not learned for.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import ClassVar

import torch

from .._checks import is_int
from ..baselines import context_key, marginal_table, retrieve
from ..evaluators import Evaluator
from ..factor_graph import FactorGraph
from ..ga import GAConfig, RolloutFitness, random_params
from ..library import BehaviorLibrary, Example
from ..plans import learn_example
from ..proposers import Cell, Proposers
from ..robot import Morphology
from ..search import table_candidates
from ..seeds import SeedPlan
from ..sim import Terrain
from ..training import LabelledSet, train
from ..verify import check_screen_budget, screen, verify
from . import methods
from .efficiency import (
    EFFICIENCY_METHODS,
    EFFICIENCY_POINTS,
    Recorded,
    cma_trace,
    ga_trace,
    running_best,
)
from .held_out import HELD_OUT_FIRST, level_spread

METHODS = ("ga", "ga_flat", "random", "graphical_model")
SCREENED_METHODS = ("graphical_model_screened", "random_screened")
#: The baselines that say what the model adds over its own library (:meth:`PaperStudy.candidates`).
BASELINES = ("retrieval", "context_free", "ga_snapped")
#: The methods of Figs. 5-6, the baselines and the screened methods (:meth:`PaperStudy.candidates`).
PROPOSERS = Proposers("paper")


PROPOSERS.register("ga", "GA (in environment)")(methods.ga)


@PROPOSERS.register("ga_flat", "GA (flat ground)")
def _ga_flat(exp: PaperStudy, cell: Cell, generator: torch.Generator) -> torch.Tensor:
    return exp.ga_gait(cell.robot, 0.0).params_tensor()[None]


PROPOSERS.register("random", "random")(methods.random)


@PROPOSERS.register("graphical_model", "graphical model")
def _graphical_model(exp: PaperStudy, cell: Cell, generator: torch.Generator) -> torch.Tensor:
    return exp.model.beams(cell.robot, cell.height, width=exp.config.width)[1]


@PROPOSERS.register("graphical_model_screened", "graphical model, screened", screened=True)
def _graphical_model_screened(exp: PaperStudy, cell: Cell, generator: torch.Generator
                              ) -> torch.Tensor:
    return gm_proposals(exp.model, cell.robot, cell.height,
                        methods.screen_budget(exp)["proposals"], exp.config.width, generator)


PROPOSERS.register("random_screened", "random, screened", screened=True)(methods.random_screened)
PROPOSERS.register("retrieval", "retrieval (nearest library gaits)")(methods.retrieval)
PROPOSERS.register("context_free", "context-free (marginal levels)")(methods.context_free)
PROPOSERS.register("ga_snapped", "GA gait on the 21-level grid")(methods.ga_snapped)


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

@dataclass(frozen=True)
class ExperimentConfig:
    """``conf/experiment/*.yaml``."""

    #: the settings' name in messages
    group: ClassVar[str] = "experiment"

    robots: tuple[str, ...] = ("normal", "tall")
    heights: tuple[float, ...] = (0.0, 0.005, 0.01, 0.02, 0.03, 0.04, 0.05)
    rollouts: int = 8
    #: the beam width: the model's beams, and as many gaits from every other method
    width: int = 8
    seed: int = 1_000_000
    efficiency_heights: tuple[float, ...] = (0.0, 0.02, 0.05)
    efficiency_budget: int = 64       # candidates per method
    efficiency_rollouts: int = 2      # rollouts per candidate
    generalization: bool = True
    generalization_heights: tuple[float, ...] = (0.0, 0.02, 0.05)
    filmstrip_height: float = 0.05
    bootstrap_resamples: int = 2000
    ga: dict = field(default_factory=dict)
    #: ``{proposals, screen_rollouts, keep}`` of the screened methods; empty: none
    screen: dict = field(default_factory=dict)
    #: also run :data:`BASELINES`
    baselines: bool = True
    #: leave-one-context-out over this many of the library's contexts (None: all; 0: none)
    held_out_contexts: int | None = None
    #: rollouts of every kept gait on fresh seeds (None: ``rollouts``); with n of them the
    #: smallest two-sided Wilcoxon p is 2 / 2**n, which Holm's first threshold over the
    #: cells must exceed for any win to be declared
    fresh_rollouts: int | None = None
    #: :func:`dcgait.baselines.split_contexts`: which held-out contexts choose the
    #: proposer (validation) and which judge it (test)
    split_seed: int = 0
    #: heights the library lacks, for ``dcgait reproduce``'s ``heights`` stage (Figs. 5-6 and
    #: its baselines there, the GA learned for each)
    lacking_heights: tuple[float, ...] = (0.015, 0.025, 0.035, 0.045)
    #: the transfer ranker's designs (:mod:`dcgait.transfer`), every combination tried and
    #: one chosen on the validation contexts: the distance's height and length scales
    #: (metres) and how many of its top gaits the protocol's rollouts choose among (more
    #: than ``width`` spends more rollouts than its rivals)
    transfer_height_scales: tuple[float, ...] = (0.005, 0.01, 0.02)
    transfer_length_scales: tuple[float, ...] = (0.05, 0.2)
    top_gaits: tuple[int, ...] = (1, 3, 8)
    #: rollouts of each library gait in each library context for the cross-evaluation
    #: (None: ``rollouts``)
    transfer_rollouts: int | None = None

    def __post_init__(self) -> None:
        check_screen_budget(self.screen, f"{self.group}.screen")
        for name in ("transfer_height_scales", "transfer_length_scales"):
            values = getattr(self, name)
            if not values or not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                     and math.isfinite(v) and v > 0 for v in values):
                raise ValueError(f"experiment.{name}={list(values)!r}: give one or more "
                                 f"positive lengths in metres")
        if not self.top_gaits or not all(
                is_int(k) and k > 0 for k in self.top_gaits):
            raise ValueError(f"experiment.top_gaits={list(self.top_gaits)!r}"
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


class PaperStudy:
    """Everything one reproduction needs: the world, the library, the model, an evaluator.

    Args:
        library: the behavior library (the model was trained on it).
        model: the trained factor graph (its features and levels).
        evaluator: where rollouts run.
        config: the protocol.
        terrain: the terrain of every cell but its obstacle height (default: the flat
            default :class:`~dcgait.sim.Terrain`).
        cache: side library for GA gaits of heights the library lacks.
    """

    def __init__(self, library: BehaviorLibrary, model: FactorGraph, evaluator: Evaluator,
                 config: ExperimentConfig, terrain: Terrain | None = None,
                 cache: Path | None = None, train_config: dict | None = None) -> None:
        self.library, self.model, self.evaluator, self.config = library, model, evaluator, config
        # what retrieval and the context-free model answer from, in the model's features
        self.pool, self.baseline_model = library, model
        self.context_free = methods.context_free_beams(library, model.discretization,
                                                       config.width)
        self.terrain = terrain or Terrain()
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
        """The study's terrain at obstacle height ``height`` (metres)."""
        return replace(self.terrain, obstacle_height=height)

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
        discretization = self.model.discretization
        recorded["graphical_model"](gm_proposals(self.model, robot, height, budget,
                                                 cfg.width, generator))
        levels, _ = table_candidates(marginal_table(self.library, discretization),
                                     cfg.width, budget, generator)
        recorded["context_free"](discretization.to_values(levels[:budget]).double())
        recorded["random"](random_params(budget, generator))
        cma_trace(recorded["cma_es"], budget, cfg.seed)
        ga_trace(recorded["ga_scratch"], budget, cfg.seed,
                 population=max(4, min(20, budget // 4 // 2 * 2)))
        recorded["retrieval"](retrieve(self.library, self.model.spec, robot, height, budget))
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
        """The library's contexts (:func:`dcgait.baselines.context_key`) that
        :meth:`leave_one_context_out` holds out, in library order."""
        keys = list(dict.fromkeys(context_key(ex) for ex in self.library))
        n = self.config.held_out_contexts
        return keys if n is None else keys[:n]

    def _without(self, key: tuple) -> tuple[list[Example], list[Example], FactorGraph]:
        """The context's examples, the rest of the library, and the model retrained on it."""
        held = [ex for ex in self.library if context_key(ex) == key]
        rest = [ex for ex in self.library if context_key(ex) != key]
        return held, rest, self._trained(rest)

    def _trained(self, examples: list[Example]) -> FactorGraph:
        """The model's features and levels trained on ``examples`` alone (seed 0)."""
        spec = self.model.spec
        return train(FactorGraph(spec), LabelledSet.from_library(
            examples, spec, self.model.discretization), self.train_config, seed=0)[0]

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
        robot, height, n = held[0].morphology, held[0].obstacle_height, self.config.width
        generator = self.plan.held_out_context_generator()
        gaits = torch.stack([ex.params_tensor() for ex in rest])
        proposals = {
            "ga": max(held, key=lambda ex: ex.reward).params_tensor()[None],
            "random": random_params(n, generator, symmetric=True, low=self.random_low,
                                    high=self.random_high),
            "graphical_model": model.beams(robot, height, width=n)[1],
            "retrieval": retrieve(rest, model.spec, robot, height, n),
            "context_free": methods.context_free_beams(rest, model.discretization, n),
            "graphical_model_modes": model.rank(gaits, robot, height, n=n)[0],
            "graphical_model_gaits": model.rank(gaits, robot, height, n=n, snap=False)[0],
            "graphical_model_refined": model.refine(gaits, robot, height, n=n)[0]}
        rows = []
        for method, params in proposals.items():
            spread = level_spread(model.discretization.to_levels(params))
            rows += [r | {"spread": spread}
                     for r in self._judge(method, robot.name, robot, height, params)]
            if method in HELD_OUT_FIRST:
                rows += [r | {"spread": None} for r in self._judge(
                    HELD_OUT_FIRST[method], robot.name, robot, height, params[:1],
                    choose=False)]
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
        model = self._trained(rest)
        robot = held[0].morphology
        context_free = methods.context_free_beams(rest, model.discretization, self.config.width)
        rows = []
        for h_index, height in enumerate(self.config.generalization_heights):
            generator = self.plan.held_out_robot_generator(h_index)
            proposals = {
                "graphical_model": model.beams(robot, height, width=self.config.width)[1],
                "random": random_params(self.config.width, generator,
                                        low=self.random_low, high=self.random_high),
                "retrieval": retrieve(rest, model.spec, robot, height, self.config.width),
                "context_free": context_free}
            gait = self.ga_gait(robot, height).params_tensor()
            proposals["ga"] = gait[None]
            proposals["ga_snapped"] = model.discretization.snap(gait)[None]
            for method, params in proposals.items():
                rows += self._judge(method, robot_name, robot, height, params)
        return rows


def gm_proposals(model: FactorGraph, robot: Morphology, height: float, budget: int, width: int,
                 generator: torch.Generator) -> torch.Tensor:
    """``budget x 48`` candidates from the graphical model: its ``width`` beams, then draws
    from its per-parameter distributions (:meth:`dcgait.factor_graph.FactorGraph.candidates`)."""
    return model.candidates(robot, height, "walk", width, budget, generator)[1][:budget]


#: the rivals of the model on robots it never saw (:meth:`PaperStudy.leave_one_morphology_out`)
GENERALIZATION_RIVALS = ("random", "retrieval", "context_free", "ga_snapped", "ga")


