"""Beyond the paper (its Sec. VI): gaits for robots no library holds, and for failed joints.

Two models are compared, under the protocol of Figs. 5–6 (``width`` proposals, each
judged by ``rollouts`` seeded simulations, the best median kept):

- ``gm_paper``: the factor graph trained on the paper's 27 examples with the paper's features
  (blind to damage: for a damaged robot it proposes the intact robot's gaits);
- ``gm_expanded``: trained on the paper's, the expanded (sampled and damaged robots) and the
  damage adaptation library (the paper's robots with failed joints, GA warm-started from
  their intact gaits), with damage features (``conf/features/expanded.yaml``);

against what the libraries give without a model, each with as many candidates:

- ``retrieval``: the gaits of the nearest library contexts under the expanded model's own
  context features (:func:`dcgait.baselines.retrieve`, over every library it learned from);
- ``context_free``: the beams of the libraries' marginal level distributions (the factor
  graph without context features);
- ``random``: uniform within the range the GA's gaits span over every library, symmetric
  coupling;

and references:

- ``ga``, a GA run from scratch on the cell with the expanded library's settings, and
  ``ga_snapped``, its gait snapped to the 21-level grid (the best a model on the grid could
  answer, as far as that GA knows);
- on **damaged robots** (``config.damaged`` x ``config.damaged_heights``) also ``intact``,
  the gait the system runs before the damage — the expanded model's beams for the intact
  robot, the best of them on the *intact* robot — which is what the robot keeps walking with
  if nothing adapts; and ``intact_ga``, the intact preset's GA gait from the paper's library
  (1,100 rollouts of search). ``gm_expanded_blind`` verifies the expanded model's
  intact-robot beams on the damaged robot (re-selection without the damage features);
  ``gm_paper`` cannot see damage at all.

**Fresh rollouts**: each method chooses on the protocol's rollouts (``phase`` "protocol");
its kept gait is rolled out again on ``fresh_rollouts`` fresh seeds
(:meth:`dcgait.seeds.SeedPlan.fresh`, ``phase`` "fresh"), and every reported figure and
paired test (Wilcoxon by seed, Holm across the cells of a case,
:func:`dcgait.studies.paper.paired_tests`) is on those.

**Adapting with the same budget** (``config.screen``): the ``adapt_*`` methods spend the
protocol's rollouts on more, and more varied, proposals: ``screen.proposals`` (a model's
beams, then draws from its per-parameter distributions; uniform draws for
``adapt_random``), each judged on ``screen.screen_rollouts`` seeds, the ``screen.keep`` best
confirmed on the ``rollouts`` seeds (:func:`dcgait.verify.screen`).

**Sample efficiency**: the best median so far against rollouts spent, for sampling from each
model's distribution (its beams first), retrieval (nearest first) and uniform random
sampling; each method's final incumbent is re-rolled on the fresh seeds. The target is 90 %
of the GA's fresh reward on unseen robots and the ``intact`` gait's on damaged ones.

Every rollout is returned as a row (the keys of :meth:`dcgait.studies.paper.PaperStudy.figure`
plus ``case``), so :func:`dcgait.studies.paper.summarize` and the plots apply unchanged.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import ClassVar

import torch

from .._io import atomic_write_text
from ..baselines import retrieve
from ..evaluators import Evaluator
from ..factor_graph import FactorGraph
from ..ga import GAConfig, RolloutFitness, random_params
from ..library import BehaviorLibrary, Example
from ..plans import learn_example
from ..proposers import Cell, Proposers
from ..robot import JointFault, Morphology
from ..seeds import SeedPlan
from ..sim import Terrain
from ..verify import check_screen_budget, screen, verify
from . import methods
from .efficiency import Recorded, rollouts_to_reach, running_best
from .paper import gm_proposals
from .stats import median_of, paired_tests

UNSEEN_METHODS = ("ga", "ga_snapped", "gm_expanded", "gm_paper", "retrieval", "context_free",
                  "random")
DAMAGED_METHODS = ("intact", "intact_ga", "ga", "ga_snapped", "gm_expanded",
                   "gm_expanded_blind", "gm_paper", "retrieval", "context_free", "random")
MODELS = ("gm_expanded", "gm_paper")
#: Per case, the rivals each model's kept gait is tested against on the fresh rollouts.
RIVALS = {"unseen": ("retrieval", "random", "context_free", "ga", "ga_snapped"),
          "damaged": ("intact", "retrieval", "random", "context_free", "intact_ga", "ga")}
#: Comparisons of one model with the other, or with itself blind to the damage.
EXTRA_RIVALS = {("unseen", "gm_expanded"): ("gm_paper",),
                ("damaged", "gm_expanded"): ("gm_expanded_blind", "gm_paper")}
#: The reference of each case's sample-efficiency target.
REFERENCE = {"unseen": "ga", "damaged": "intact"}
#: The same budget spent on screening more proposals (``BeyondConfig.screen``), per case.
ADAPT_METHODS = {"unseen": ("adapt_gm_expanded", "adapt_gm_paper", "adapt_random"),
                 "damaged": ("adapt_gm_expanded", "adapt_gm_expanded_blind", "adapt_gm_paper",
                             "adapt_random")}
ADAPT_RIVALS = {"unseen": ("retrieval", "random", "adapt_random"),
                "damaged": ("intact", "retrieval", "adapt_random", "adapt_gm_expanded_blind")}
#: The references beside each case's screened methods in the report.
ADAPT_REFERENCES = {"unseen": ("retrieval", "random"),
                    "damaged": ("intact", "intact_ga", "retrieval")}


#: Every method of the study (:meth:`BeyondStudy.proposals`).
PROPOSERS = Proposers("beyond")


PROPOSERS.register("ga", "GA from scratch")(methods.ga)
PROPOSERS.register("ga_snapped", "GA gait snapped to the grid")(methods.ga_snapped)


@PROPOSERS.register("intact", "intact robot's gait (expanded model)")
def _intact(study: BeyondStudy, cell: Cell, generator: torch.Generator) -> torch.Tensor:
    # chosen before the damage, on the intact robot
    intact = cell.robot.intact
    beams = study.beams("gm_expanded", intact, cell.height)
    _, best = verify(beams, intact, study.world(cell.height), study.evaluator, study.seeds)
    return beams[best:best + 1]


@PROPOSERS.register("intact_ga", "intact robot's GA gait")
def _intact_ga(study: BeyondStudy, cell: Cell, generator: torch.Generator) -> torch.Tensor:
    best = max(study.paper.select(cell.base.name, cell.height), key=lambda ex: ex.reward)
    return best.params_tensor()[None]


def _beams_of(model: str, blind: bool = False):
    def propose(study: BeyondStudy, cell: Cell, generator: torch.Generator) -> torch.Tensor:
        return study.beams(model, cell.robot.intact if blind else cell.robot, cell.height)
    return propose


PROPOSERS.register("gm_expanded", "graphical model, expanded library")(_beams_of("gm_expanded"))
PROPOSERS.register("gm_expanded_blind", "expanded model, damage hidden")(
    _beams_of("gm_expanded", blind=True))
PROPOSERS.register("gm_paper", "graphical model, paper's library")(_beams_of("gm_paper"))


PROPOSERS.register("retrieval", "retrieval (nearest library gaits)")(methods.retrieval)
PROPOSERS.register("context_free", "context-free model")(methods.context_free)
PROPOSERS.register("random", "random")(methods.random)


def _screened_model(model: str, blind: bool = False):
    """Screened proposals of a model: its beams, then draws from its distributions."""
    def propose(study: BeyondStudy, cell: Cell, generator: torch.Generator) -> torch.Tensor:
        seen = cell.robot.intact if blind else cell.robot
        return gm_proposals(study.models[model], seen, cell.height,
                            methods.screen_budget(study)["proposals"], study.config.width,
                            generator)
    return propose


PROPOSERS.register("adapt_gm_expanded", "graphical model, expanded library, screened",
                   screened=True)(_screened_model("gm_expanded"))
PROPOSERS.register("adapt_gm_expanded_blind", "expanded model, damage hidden, screened",
                   screened=True)(_screened_model("gm_expanded", blind=True))
PROPOSERS.register("adapt_gm_paper", "graphical model, paper's library, screened",
                   screened=True)(_screened_model("gm_paper"))


PROPOSERS.register("adapt_random", "random, screened", screened=True)(methods.random_screened)


#: Every method's label.
LABELS = PROPOSERS.labels()


@dataclass(frozen=True)
class BeyondConfig:
    """``conf/beyond/*.yaml``.

    ``robots`` are :class:`~dcgait.robot.Morphology` dicts; ``damaged`` entries are
    ``{name, base: <preset>, faults: [...]}`` (faults as :class:`~dcgait.robot.JointFault`
    accepts them).
    """

    #: the settings' name in messages
    group: ClassVar[str] = "beyond"
    robots: tuple[dict, ...] = ()
    heights: tuple[float, ...] = (0.005, 0.025, 0.045)
    damaged: tuple[dict, ...] = ()
    damaged_heights: tuple[float, ...] = (0.0, 0.03)
    rollouts: int = 8
    width: int = 8
    seed: int = 2_000_000
    efficiency_budget: int = 32
    efficiency_rollouts: int = 2
    ga: dict = field(default_factory=dict)
    bootstrap_resamples: int = 2000
    fresh_rollouts: int = 8
    #: ``{proposals, screen_rollouts, keep}``; empty: no ``adapt_*`` methods
    screen: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        check_screen_budget(self.screen, f"{self.group}.screen")

    def methods(self, case: str) -> tuple[str, ...]:
        """The methods run on a cell of ``case`` ("unseen" or "damaged")."""
        base = UNSEEN_METHODS if case == "unseen" else DAMAGED_METHODS
        return base + (ADAPT_METHODS[case] if self.screen else ())

    def to_dict(self) -> dict:
        return asdict(self)

    def unseen_robots(self) -> list[Morphology]:
        robots = []
        for i, doc in enumerate(self.robots):
            try:
                robots.append(Morphology(**doc))
            except (TypeError, ValueError) as e:
                raise ValueError(f"beyond.robots[{i}]: {e}") from None
        return robots

    def damaged_robots(self) -> list[tuple[Morphology, Morphology]]:
        """(damaged robot, its intact preset) per ``damaged`` entry."""
        robots = []
        for i, doc in enumerate(self.damaged):
            if not isinstance(doc, dict) or set(doc) != {"name", "base", "faults"}:
                raise ValueError(f"beyond.damaged[{i}]: expected keys name, base, faults")
            try:
                base = Morphology.preset(doc["base"])
                faults = [JointFault.coerce(f) for f in doc["faults"]]
                robots.append((base.with_faults(faults, doc["name"]), base))
            except ValueError as e:
                raise ValueError(f"beyond.damaged[{i}]: {e}") from None
            if not faults:
                raise ValueError(f"beyond.damaged[{i}] ({doc['name']}): no faults")
        return robots


class BeyondStudy:
    """The unseen-robot and damaged-robot evaluations.

    Args:
        models: the factor graphs by name, ``{"gm_paper": model, "gm_expanded": model}``;
            each carries its own features and levels.
        paper_library: the paper's library (the intact robots' gaits).
        expanded_library: the other libraries the expanded model learned from (merged).
        evaluator: where rollouts run.
        config: the protocol.
        terrain: the terrain of every cell but its obstacle height (default: the flat
            default :class:`~dcgait.sim.Terrain`).

    Raises:
        ValueError: when a test cell is in a library (it would not be unseen), or a damaged
            robot's preset has no gait in the paper's library at a tested height.
    """

    def __init__(self, models: dict[str, FactorGraph],
                 paper_library: BehaviorLibrary, expanded_library: BehaviorLibrary,
                 evaluator: Evaluator, config: BeyondConfig, terrain: Terrain | None = None,
                 ) -> None:
        missing = set(MODELS) - set(models)
        if missing:
            raise ValueError(f"beyond: models {sorted(missing)} are missing")
        self.models, self.paper, self.evaluator, self.config = (models, paper_library,
                                                                evaluator, config)
        self.terrain = terrain or Terrain()
        self.plan = SeedPlan(config.seed)
        self.seeds = self.plan.protocol(config.rollouts)
        self.fresh_seeds = self.plan.fresh(config.fresh_rollouts)
        self.screen_seeds = self.plan.screen(config.screen.get("screen_rollouts", 0))
        examples = list(paper_library) + list(expanded_library)
        # what retrieval and the context-free model answer from: every library gm_expanded
        # learned from, in its features and on its grid
        self.pool = BehaviorLibrary(examples)
        self.baseline_model = models["gm_expanded"]
        self.context_free = methods.context_free_beams(
            self.pool, self.baseline_model.discretization, config.width)
        self._ga: dict[tuple, Example] = {}
        params = torch.stack([ex.params_tensor() for ex in examples])
        self.random_low, self.random_high = params.min(0).values, params.max(0).values
        self.unseen = config.unseen_robots()
        self.damaged = config.damaged_robots()
        known = {(ex.morphology.identity(), round(ex.obstacle_height, 6)) for ex in examples}
        for robot in self.unseen:
            for height in config.heights:
                if (robot.identity(), round(height, 6)) in known:
                    raise ValueError(f"beyond: {robot.name} at {height} m is in a library, so "
                                     f"it is not unseen; choose another robot or height")
        for robot, base in self.damaged:
            for height in config.damaged_heights:
                if (robot.identity(), round(height, 6)) in known:
                    raise ValueError(f"beyond: {robot.name} at {height} m is in a library")
                if not paper_library.select(base.name, height):
                    raise ValueError(f"beyond: the paper's library has no {base.name} gait at "
                                     f"{height} m to serve as the intact baseline")

    def world(self, height: float) -> Terrain:
        """The study's terrain at obstacle height ``height`` (metres)."""
        return replace(self.terrain, obstacle_height=height)

    def cells(self) -> list[tuple[str, Morphology, Morphology | None, float]]:
        """(case, robot, intact preset or None, height) of every cell, in run order."""
        cells = [("unseen", robot, None, h) for robot in self.unseen for h in self.config.heights]
        cells += [("damaged", robot, base, h) for robot, base in self.damaged
                  for h in self.config.damaged_heights]
        return cells

    def beams(self, method: str, robot: Morphology, height: float) -> torch.Tensor:
        """A model's ``width`` beams for a robot (its faults included), ``n x 48``."""
        return self.models[method].beams(robot, height, width=self.config.width)[1]

    def ga_gait(self, robot: Morphology, height: float) -> Example:
        """The GA from scratch on a cell (seed 0, ``config.ga``), run once per cell."""
        key = (robot.identity(), round(height, 6))
        if key not in self._ga:
            self._ga[key] = learn_example(robot, self.world(height), GAConfig(**self.config.ga),
                                          0, self.evaluator, progress=False)
        return self._ga[key]

    def proposals(self, method: str, robot: Morphology, base: Morphology | None,
                  height: float, generator: torch.Generator) -> torch.Tensor:
        """The candidates a method of :data:`PROPOSERS` proposes for a cell, ``n x 48``."""
        return PROPOSERS.propose(method, self, Cell(robot, height, base), generator)

    def cell(self, case: str, robot: Morphology, base: Morphology | None,
             height: float) -> list[dict]:
        """Every rollout of every method on one cell: the choosing ones (``phase``
        "protocol") and the kept gait's fresh ones (``phase`` "fresh")."""
        rows = []
        for m_index, method in enumerate(self.config.methods(case)):
            generator = self.plan.cell_generator(round(height * 1000), m_index)
            params = self.proposals(method, robot, base, height, generator)
            if PROPOSERS[method].screened:
                results, best = screen(params, robot, self.world(height), self.evaluator,
                                       self.screen_seeds, self.seeds,
                                       self.config.screen["keep"])
            else:
                results, best = verify(params, robot, self.world(height), self.evaluator,
                                       self.seeds)
            runs = [("protocol", c, rs) for c, rs in enumerate(results)]
            if self.fresh_seeds:
                fresh, _ = verify(params[best:best + 1], robot, self.world(height),
                                  self.evaluator, self.fresh_seeds)
                runs.append(("fresh", best, fresh[0]))
            for phase, c, rs in runs:
                rows += [{"case": case, "method": method, "robot": robot.name,
                          "height": height, "phase": phase, "candidate": c,
                          "chosen": c == best, "seed": r.seed, "x_dist": r.x_dist,
                          "y_dist": r.y_dist, "reward": r.reward, "fell": r.fell}
                         for r in rs]
        return rows

    def efficiency(self, robot: Morphology, height: float
                   ) -> tuple[dict[str, list[float]], dict[str, float]]:
        """Best median reward so far after each candidate (each model's sampling, retrieval,
        random), and each method's final incumbent's median on the fresh seeds."""
        cfg = self.config
        fitness = RolloutFitness(self.evaluator, robot, self.world(height),
                                 self.plan.efficiency(cfg.efficiency_rollouts))
        generator = self.plan.efficiency_generator()
        recorded = {method: Recorded(fitness) for method in EFFICIENCY_METHODS}
        for method in MODELS:
            recorded[method](gm_proposals(self.models[method], robot, height,
                                          cfg.efficiency_budget, cfg.width, generator))
        recorded["retrieval"](retrieve(self.pool, self.models["gm_expanded"].spec, robot,
                                       height, cfg.efficiency_budget))
        recorded["random"](random_params(cfg.efficiency_budget, generator, symmetric=True,
                                         low=self.random_low, high=self.random_high))
        traces, fresh = {}, {}
        again = RolloutFitness(self.evaluator, robot, self.world(height),
                               self.fresh_seeds or self.seeds)
        incumbents = []
        for method, record in recorded.items():
            params, scores = record.candidates(cfg.efficiency_budget)
            traces[method] = running_best(scores)
            incumbents.append(params[int(torch.argmax(scores))])
        fresh = dict(zip(recorded, again(torch.stack(incumbents)).tolist()))
        return traces, fresh

    def run(self, progress=None, checkpoint: Path | None = None, key: str = ""
            ) -> tuple[list[dict], list[dict], dict, dict]:
        """Every cell and its sample-efficiency traces.

        Args:
            progress: a tqdm bar, advanced once per cell.
            checkpoint: a JSON file that keeps every finished cell, so that a stopped run
                resumes at the next one; it is only reused when its ``key`` matches.
            key: what the cells depend on (settings, libraries, models), e.g. a digest.

        Returns:
            ``(rows, efficiency_rows, traces, targets)``: every rollout; per cell and method
            the best median reached, its fresh median and the rollouts it took to reach the
            target; the traces and targets keyed by (robot name, height), for
            :func:`dcgait.studies.paper.plot_efficiency`.
        """
        done: dict[str, dict] = {}
        if checkpoint is not None and Path(checkpoint).exists():
            doc = json.loads(Path(checkpoint).read_text())
            done = doc.get("cells", {}) if doc.get("key") == key else {}
        rows, efficiency_rows, traces, targets = [], [], {}, {}
        for case, robot, base, height in self.cells():
            name = f"{case}/{robot.name}/{height:.6f}"
            if name not in done:
                done[name] = self._cell_and_efficiency(case, robot, base, height)
                if checkpoint is not None:
                    atomic_write_text(checkpoint, json.dumps({"key": key, "cells": done}))
            cell = done[name]
            rows += cell["rows"]
            efficiency_rows += cell["efficiency"]
            traces[(robot.name, height)] = cell["traces"]
            targets[(robot.name, height)] = cell["target"]
            if progress:
                progress.update(1)
        return rows, efficiency_rows, traces, targets

    def _cell_and_efficiency(self, case: str, robot: Morphology, base: Morphology | None,
                             height: float) -> dict:
        cell_rows = self.cell(case, robot, base, height)
        reference = REFERENCE[case]
        phase = "fresh" if self.fresh_seeds else "protocol"
        reward = median_of(cell_rows, phase, method=reference)
        # 90 % of a positive GA reward; the intact gait's own reward on a damaged robot
        target = 0.9 * reward if case == "unseen" and reward > 0 else reward
        traces, fresh = self.efficiency(robot, height)
        efficiency_rows = [{
            "case": case, "robot": robot.name, "height": height, "method": method,
            "best": trace[-1], "fresh_best": fresh[method], "reference": reference,
            "reference_reward": reward, "target": target,
            "rollouts_to_target": rollouts_to_reach(trace, target,
                                                    self.config.efficiency_rollouts)}
            for method, trace in traces.items()]
        return {"rows": cell_rows, "efficiency": efficiency_rows, "traces": traces,
                "target": target}


EFFICIENCY_METHODS = (*MODELS, "retrieval", "random")


def comparisons(config: BeyondConfig, rows: list[dict]) -> list[dict]:
    """Every model's kept gait against its case's rivals on the fresh rollouts
    (:func:`dcgait.studies.paper.paired_tests`: Wilcoxon by seed, Holm across the cells of one
    case and comparison); each test dict gets its ``case``."""
    out = []
    for case in ("unseen", "damaged"):
        mine = [r for r in rows if r["case"] == case]
        adapted = [m for m in ADAPT_METHODS[case] if m != "adapt_random"] if config.screen else []
        for model in (*MODELS, *adapted):
            rivals = ADAPT_RIVALS[case] if PROPOSERS[model].screened else \
                RIVALS[case] + EXTRA_RIVALS.get((case, model), ())
            out += [t | {"case": case} for t in paired_tests(
                mine, model, tuple(r for r in rivals if r != model))]
    return out
