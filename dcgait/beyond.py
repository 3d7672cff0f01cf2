"""Beyond the paper (its Sec. VI): gaits for robots no library holds, and for failed joints.

Two models are compared, under the protocol of Figs. 5–6 (``candidates`` proposals, each
judged by ``rollouts`` seeded simulations, the best median kept):

- ``gm_paper``: the factor graph trained on the paper's 27 examples with the paper's features
  (blind to damage: for a damaged robot it proposes the intact robot's gaits);
- ``gm_expanded``: trained on the paper's, the expanded (sampled and damaged robots) and the
  damage adaptation library (the paper's robots with failed joints, GA warm-started from
  their intact gaits), with damage features (``conf/features/expanded.yaml``);

against ``random`` (uniform within the range the GA's gaits span over every library,
symmetric coupling) and a reference:

- on **unseen robots** (``config.robots`` x ``config.heights``, none of them in either
  library): ``ga``, a GA run from scratch with the expanded library's settings;
- on **damaged robots** (``config.damaged`` x ``config.damaged_heights``): ``intact``, the
  gait the system runs before the damage — the expanded model's beams for the intact robot,
  the best of them on the *intact* robot — which is what the robot keeps walking with if
  nothing adapts; and ``intact_ga``, the intact preset's GA gait from the paper's library
  (1,100 rollouts of search). Two controls separate the parts of adapting:
  ``gm_expanded_blind`` verifies the expanded model's intact-robot beams on the damaged
  robot (re-selection without the damage features), and ``gm_paper``, which cannot see
  damage, does the same with the paper's model.

**Held-out rollouts**: a method that keeps the best of several candidates is judged on the
same rollouts it chose by, which favours it over a single gait (the intact baseline: a
method whose candidates include the intact gait can then only tie or win). So each method's
kept gait is also rolled out on ``heldout_rollouts`` fresh seeds (from ``seed + 1000``),
rows with ``heldout`` true, and the report judges the claims on those as well.

**Adapting with the same budget** (``config.adapt``): the paper's protocol spends its 64
rollouts on 8 beams, which differ from each other in one to three of 48 levels — nearly one
gait judged eight times. The ``adapt_*`` methods spend the same rollouts on more, and more
varied, proposals: ``adapt.candidates`` (a model's beams, then draws from its per-parameter
distributions; uniform draws for ``adapt_random``), each judged on ``adapt.screen_rollouts``
seeds, the ``adapt.keep`` best confirmed on the ``rollouts`` seeds
(:func:`dcgait.search.screen`). On a damaged robot this is what a robot that knows its
fault would do with a few dozen trials; ``adapt_gm_expanded_blind`` (the intact robot's
distribution) and ``adapt_random`` show what the damage features and the model add.

**Sample efficiency**: the best median so far against rollouts spent, for sampling from each
model's distribution (its beams first) and uniform random sampling; the target is 90 % of
the GA's reward on unseen robots and the ``intact`` gait's reward on damaged ones.

Every rollout is returned as a row (the keys of :meth:`dcgait.experiments.Experiment.figure`
plus ``case``), so :func:`dcgait.experiments.summarize` and the plots apply unchanged.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import torch

from .evaluators import Evaluator
from .experiments import gm_proposals, median_of, rollouts_to_reach, running_best, summarize
from .factor_graph import FactorGraph
from .features import Discretization
from .ga import GAConfig, RolloutFitness, random_params
from .library import BehaviorLibrary, learn_example
from .robot import JointFault, Morphology
from .search import check_screen_budget, infer_beams, screen, verify
from .sim import Terrain

UNSEEN_METHODS = ("ga", "gm_expanded", "gm_paper", "random")
DAMAGED_METHODS = ("intact", "intact_ga", "gm_expanded", "gm_expanded_blind", "gm_paper",
                   "random")
LABELS = {"ga": "GA from scratch (280 rollouts)",
          "intact": "intact robot's gait (expanded model)",
          "intact_ga": "intact robot's GA gait",
          "gm_expanded": "graphical model, expanded library",
          "gm_expanded_blind": "expanded model, damage hidden",
          "gm_paper": "graphical model, paper's library", "random": "random"}
#: The method each case's claims and sample-efficiency targets measure against.
RIVALS = {"unseen": "random", "damaged": "intact"}
MODELS = ("gm_expanded", "gm_paper")
#: The same budget spent on screening more proposals (``BeyondConfig.adapt``), per case.
ADAPT_METHODS = {"unseen": ("adapt_gm_expanded", "adapt_gm_paper", "adapt_random"),
                 "damaged": ("adapt_gm_expanded", "adapt_gm_expanded_blind", "adapt_gm_paper",
                             "adapt_random")}
LABELS.update({f"adapt_{m}": f"{LABELS[m]}, screened"
               for m in ("gm_expanded", "gm_expanded_blind", "gm_paper", "random")})
ADAPT_CLAIMS = {
    "unseen": [("adapt_gm_expanded", "random"), ("adapt_gm_paper", "random"),
               ("adapt_gm_expanded", "adapt_random"), ("adapt_gm_paper", "adapt_random")],
    "damaged": [("adapt_gm_expanded", "intact"), ("adapt_gm_paper", "intact"),
                ("adapt_gm_expanded", "intact_ga"),
                ("adapt_gm_expanded", "adapt_gm_expanded_blind"),
                ("adapt_gm_expanded", "adapt_random")]}
#: The references beside each case's screened methods in the report.
ADAPT_REFERENCES = {"unseen": ("random",), "damaged": ("intact", "intact_ga")}


@dataclass(frozen=True)
class BeyondConfig:
    """``conf/beyond/*.yaml``.

    ``robots`` are :class:`~dcgait.robot.Morphology` dicts; ``damaged`` entries are
    ``{name, base: <preset>, faults: [...]}`` (faults as :class:`~dcgait.robot.JointFault`
    accepts them).
    """

    robots: tuple[dict, ...] = ()
    heights: tuple[float, ...] = (0.005, 0.025, 0.045)
    damaged: tuple[dict, ...] = ()
    damaged_heights: tuple[float, ...] = (0.0, 0.03)
    rollouts: int = 8
    candidates: int = 8
    seed: int = 2_000_000
    efficiency_budget: int = 32
    efficiency_rollouts: int = 2
    ga: dict = field(default_factory=dict)
    bootstrap_resamples: int = 2000
    heldout_rollouts: int = 8
    #: ``{candidates, screen_rollouts, keep}``; empty: no ``adapt_*`` methods
    adapt: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        check_screen_budget(self.adapt, "beyond.adapt")

    def methods(self, case: str) -> tuple[str, ...]:
        """The methods run on a cell of ``case`` ("unseen" or "damaged")."""
        base = UNSEEN_METHODS if case == "unseen" else DAMAGED_METHODS
        return base + (ADAPT_METHODS[case] if self.adapt else ())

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


class Beyond:
    """The unseen-robot and damaged-robot evaluations.

    Args:
        models: ``{"gm_paper": (model, discretization), "gm_expanded": (...)}``; each model
            carries its own feature spec.
        paper_library: the paper's library (the intact robots' gaits).
        expanded_library: the other libraries the expanded model learned from (merged).
        evaluator: where rollouts run.
        config: the protocol.
        terrain: terrain settings other than the height.

    Raises:
        ValueError: when a test cell is in a library (it would not be unseen), or a damaged
            robot's preset has no gait in the paper's library at a tested height.
    """

    def __init__(self, models: dict[str, tuple[FactorGraph, Discretization]],
                 paper_library: BehaviorLibrary, expanded_library: BehaviorLibrary,
                 evaluator: Evaluator, config: BeyondConfig, terrain: dict | None = None,
                 ) -> None:
        missing = set(MODELS) - set(models)
        if missing:
            raise ValueError(f"beyond: models {sorted(missing)} are missing")
        self.models, self.paper, self.evaluator, self.config = (models, paper_library,
                                                                evaluator, config)
        self.terrain = {k: v for k, v in (terrain or {}).items() if k != "obstacle_height"}
        self.seeds = [config.seed + i for i in range(config.rollouts)]
        self.heldout_seeds = [config.seed + 1000 + i for i in range(config.heldout_rollouts)]
        # screening seeds, disjoint from the confirmation (= self.seeds) and held-out ones
        self.screen_seeds = [config.seed + 100 + i
                             for i in range(config.adapt.get("screen_rollouts", 0))]
        examples = list(paper_library) + list(expanded_library)
        params = torch.stack([ex.params_tensor() for ex in examples])
        self.random_low, self.random_high = params.min(0).values, params.max(0).values
        self.unseen = config.unseen_robots()
        self.damaged = config.damaged_robots()
        known = {(_key(ex.morphology), round(ex.obstacle_height, 6)) for ex in examples}
        for robot in self.unseen:
            for height in config.heights:
                if (_key(robot), round(height, 6)) in known:
                    raise ValueError(f"beyond: {robot.name} at {height} m is in a library, so "
                                     f"it is not unseen; choose another robot or height")
        for robot, base in self.damaged:
            for height in config.damaged_heights:
                if (_key(robot), round(height, 6)) in known:
                    raise ValueError(f"beyond: {robot.name} at {height} m is in a library")
                if not paper_library.select(base.name, height):
                    raise ValueError(f"beyond: the paper's library has no {base.name} gait at "
                                     f"{height} m to serve as the intact baseline")

    def world(self, height: float) -> Terrain:
        return Terrain(obstacle_height=height, **self.terrain)

    def cells(self) -> list[tuple[str, Morphology, Morphology | None, float]]:
        """(case, robot, intact preset or None, height) of every cell, in run order."""
        cells = [("unseen", robot, None, h) for robot in self.unseen for h in self.config.heights]
        cells += [("damaged", robot, base, h) for robot, base in self.damaged
                  for h in self.config.damaged_heights]
        return cells

    def beams(self, method: str, robot: Morphology, height: float) -> torch.Tensor:
        """A model's ``candidates`` beams for a robot (its faults included), ``n x 48``."""
        model, discretization = self.models[method]
        return infer_beams(model, model.spec, discretization, robot, height,
                           width=self.config.candidates)[1]

    def proposals(self, method: str, robot: Morphology, base: Morphology | None,
                  height: float, generator: torch.Generator) -> torch.Tensor:
        """The candidates a method proposes for a cell, ``n x 48``."""
        if method == "ga":  # from scratch, seed 0, the expanded library's settings
            return learn_example(robot, self.world(height), GAConfig(**self.config.ga), 0,
                                 self.evaluator, progress=False).params_tensor()[None]
        if method == "intact_ga":
            best = max(self.paper.select(base.name, height), key=lambda ex: ex.reward)
            return best.params_tensor()[None]
        if method == "intact":  # chosen before the damage, on the intact robot
            beams = self.beams("gm_expanded", robot.intact, height)
            _, best = verify(beams, robot.intact, self.world(height), self.evaluator,
                             self.seeds)
            return beams[best:best + 1]
        if method == "gm_expanded_blind":
            return self.beams("gm_expanded", robot.intact, height)
        if method == "random":
            return random_params(self.config.candidates, generator, symmetric=True,
                                 low=self.random_low, high=self.random_high)
        if method in MODELS:
            return self.beams(method, robot, height)
        if method.startswith("adapt_") and self.config.adapt:
            n, rival = self.config.adapt["candidates"], method.removeprefix("adapt_")
            if rival == "random":
                return random_params(n, generator, symmetric=True, low=self.random_low,
                                     high=self.random_high)
            if rival in (*MODELS, "gm_expanded_blind"):
                model, discretization = self.models[rival.removesuffix("_blind")]
                seen = robot.intact if rival.endswith("_blind") else robot
                return gm_proposals(model, discretization, seen, height, n,
                                    self.config.candidates, generator)
        raise ValueError(f"method={method!r}: choose one of {list(LABELS)}")

    def cell(self, case: str, robot: Morphology, base: Morphology | None,
             height: float) -> list[dict]:
        """Every rollout of every method on one cell."""
        rows = []
        for m_index, method in enumerate(self.config.methods(case)):
            generator = torch.Generator().manual_seed(
                self.config.seed + 1000 * round(height * 1000) + m_index)
            params = self.proposals(method, robot, base, height, generator)
            if method.startswith("adapt_"):
                results, best = screen(params, robot, self.world(height), self.evaluator,
                                       self.screen_seeds, self.seeds,
                                       self.config.adapt["keep"])
            else:
                results, best = verify(params, robot, self.world(height), self.evaluator,
                                       self.seeds)
            if self.heldout_seeds:
                heldout, _ = verify(params[best:best + 1], robot, self.world(height),
                                    self.evaluator, self.heldout_seeds)
                results = [*results, heldout[0]]
            for c, rs in enumerate(results):
                rows += [{"case": case, "method": method, "robot": robot.name,
                          "height": height, "candidate": best if c == len(params) else c,
                          "chosen": c == best, "heldout": c == len(params),
                          "seed": r.seed, "x_dist": r.x_dist, "y_dist": r.y_dist,
                          "reward": r.reward, "fell": r.fell} for r in rs]
        return rows

    def efficiency(self, robot: Morphology, height: float) -> dict[str, list[float]]:
        """Best median reward so far after each candidate: each model's sampling, random."""
        cfg = self.config
        seeds = [cfg.seed + 500 + i for i in range(cfg.efficiency_rollouts)]
        fitness = RolloutFitness(self.evaluator, robot, self.world(height), seeds)
        generator = torch.Generator().manual_seed(cfg.seed + 7)
        traces = {}
        for method in MODELS:
            model, discretization = self.models[method]
            traces[method] = running_best(fitness(gm_proposals(
                model, discretization, robot, height, cfg.efficiency_budget, cfg.candidates,
                generator)))
        traces["random"] = running_best(fitness(random_params(
            cfg.efficiency_budget, generator, symmetric=True, low=self.random_low,
            high=self.random_high)))
        return traces

    def run(self, progress=None) -> tuple[list[dict], list[dict], dict, dict]:
        """Every cell and its sample-efficiency traces.

        Returns:
            ``(rows, efficiency_rows, traces, targets)``: every rollout; per cell and method
            the best median reached and the rollouts it took to reach the target; the traces
            and targets keyed by (robot name, height), for
            :func:`dcgait.experiments.plot_efficiency`.
        """
        rows, efficiency_rows, traces, targets = [], [], {}, {}
        for case, robot, base, height in self.cells():
            cell_rows = self.cell(case, robot, base, height)
            rows += cell_rows
            key = (robot.name, height)
            reference = "ga" if case == "unseen" else RIVALS[case]
            reward = median_of(cell_rows, method=reference)
            # 90 % of a positive GA reward; the intact gait's own reward on a damaged robot
            targets[key] = 0.9 * reward if case == "unseen" and reward > 0 else reward
            traces[key] = self.efficiency(robot, height)
            for method, trace in traces[key].items():
                efficiency_rows.append({
                    "case": case, "robot": robot.name, "height": height, "method": method,
                    "best": trace[-1], "reference": reference, "reference_reward": reward,
                    "target": targets[key],
                    "rollouts_to_target": rollouts_to_reach(trace, targets[key],
                                                            self.config.efficiency_rollouts)})
            if progress:
                progress.update(1)
        return rows, efficiency_rows, traces, targets


def _key(robot: Morphology) -> tuple:
    """What makes two robots the same robot: lengths and faults, not the name."""
    return robot.coxa, robot.femur, robot.tibia, robot.faults


def report(config: BeyondConfig, rows: list[dict], summary: list[dict],
           efficiency_rows: list[dict]) -> list[str]:
    """The report's section on unseen and damaged robots (markdown lines)."""
    lines = ["## Beyond the paper: unseen robots and failed joints", "",
             "Median reward of the kept candidate (95 % bootstrap CI), protocol of Figs. 5-6 "
             f"({config.candidates} candidates x {config.rollouts} rollouts, evaluation seeds "
             f"from {config.seed}).", ""]
    heldout = summarize([{**r, "chosen": True} for r in rows if r.get("heldout")],
                        config.bootstrap_resamples) if config.heldout_rollouts else []
    for case, methods, title in (("unseen", UNSEEN_METHODS, "Unseen robots and heights"),
                                 ("damaged", DAMAGED_METHODS, "Robots with a failed joint")):
        robots = list(dict.fromkeys(r["robot"] for r in rows if r["case"] == case))
        if not robots:
            continue
        claims = [(m, RIVALS[case]) for m in MODELS]
        claims += ([("gm_expanded", "gm_paper")] if case == "unseen" else
                   [("gm_expanded", "intact_ga"), ("gm_expanded", "gm_expanded_blind"),
                    ("gm_expanded", "random")])
        lines += [f"### {title}", ""]
        lines += _tables(config, rows, summary, heldout, robots, methods, claims)
        if config.adapt:
            a = config.adapt
            budget = a["candidates"] * a["screen_rollouts"] + a["keep"] * config.rollouts
            lines += [f"#### {title}: the budget on screened proposals", "",
                      f"{a['candidates']} proposals per method (a model's {config.candidates} "
                      "beams, then draws from its per-parameter distributions; uniform draws "
                      f"for random), each on {_rollouts(a['screen_rollouts'])} (seeds from "
                      f"{config.seed + 100}); the {a['keep']} best also on the "
                      f"{config.rollouts} rollouts above, the best median over all of its "
                      f"rollouts kept: {budget} rollouts per method (the protocol above: "
                      f"{config.candidates * config.rollouts}).", ""]
            lines += _tables(config, rows, summary, heldout, robots,
                             ADAPT_REFERENCES[case] + ADAPT_METHODS[case], ADAPT_CLAIMS[case])
    lines += ["### Sample efficiency", "",
              f"Rollouts ({config.efficiency_rollouts} per candidate, up to "
              f"{config.efficiency_budget} candidates) until the best median reached the "
              "target: 90 % of the GA's reward on unseen robots, the intact robot's gait's "
              "reward on damaged ones.", "",
              "| case | robot | height | target | " + " | ".join(
                  LABELS[m] for m in (*MODELS, "random")) + " |", "|---" * 7 + "|"]
    by_cell: dict[tuple, dict] = {}
    for r in efficiency_rows:
        by_cell.setdefault((r["case"], r["robot"], r["height"], r["target"]), {})[
            r["method"]] = r
    for (case, robot, height, target), cell in by_cell.items():
        lines.append(f"| {case} | {robot} | {height:.3f} | {target:.3f} | " + " | ".join(
            _reached(cell[m]) for m in (*MODELS, "random")) + " |")
    lines.append("")
    return lines


def _tables(config: BeyondConfig, rows: list[dict], summary: list[dict], heldout: list[dict],
            robots: list[str], methods: tuple, claims: list[tuple[str, str]]) -> list[str]:
    """:func:`_table` on the rollouts that chose, then on the held-out ones."""
    lines = _table(rows, summary, robots, methods, claims)
    if heldout:
        lines += [f"The same methods' kept gaits on {config.heldout_rollouts} fresh "
                  f"rollouts (seeds from {config.seed + 1000}), which none of them was "
                  "chosen by:", ""]
        lines += _table(rows, heldout, robots, methods, claims)
    return lines


def _table(rows: list[dict], summary: list[dict], robots: list[str], methods: tuple,
           claims: list[tuple[str, str]]) -> list[str]:
    """A markdown table of median [CI] per robot, height and method, then each claim."""
    lines = ["| robot | height (m) | " + " | ".join(LABELS[m] for m in methods) + " |",
             "|---" * (len(methods) + 2) + "|"]
    wins = []
    for robot in robots:
        for height in sorted({r["height"] for r in rows if r["robot"] == robot}):
            cells = {s["method"]: s for s in summary if s["robot"] == robot
                     and s["height"] == height}
            lines.append(f"| {robot} | {height:.3f} | " + " | ".join(
                f"{cells[m]['median']:.3f} [{cells[m]['ci_low']:.3f}, "
                f"{cells[m]['ci_high']:.3f}]" for m in methods) + " |")
            wins.append((robot, height, {m: cells[m]["median"] for m in methods}))
    lines.append("")
    for method, rival in claims:
        beat = [(r, h) for r, h, med in wins if med[method] > med[rival]]
        short = [f"{r} {h:.3f} m ({med[method]:.3f} vs {med[rival]:.3f}, short by "
                 f"{med[rival] - med[method]:.3f})" for r, h, med in wins
                 if med[method] <= med[rival]]
        lines.append(f"- **{LABELS[method]} beats {LABELS[rival]}** in {len(beat)} of "
                     f"{len(wins)} cells" + (f"; not in {'; '.join(short)}" if short
                                             else "") + ".")
    return lines + [""]


def _rollouts(n: int) -> str:
    return f"{n} rollout" + ("s" if n != 1 else "")


def _reached(row: dict) -> str:
    need = row["rollouts_to_target"]
    return f"{need} (best {row['best']:.3f})" if need is not None else \
        f"not reached (best {row['best']:.3f})"


def plot_cells(summary: list[dict], rows: list[dict], case: str, path, methods=None):
    """One panel per robot of ``case``: median reward (95 % CI) of each method over height
    (``methods``: default the Figs. 5-6 protocol's methods of the case)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    methods = methods or (UNSEEN_METHODS if case == "unseen" else DAMAGED_METHODS)
    robots = list(dict.fromkeys(r["robot"] for r in rows if r["case"] == case))
    cols = min(2, len(robots))
    nrows = -(-len(robots) // cols)
    fig, axes = plt.subplots(nrows, cols, figsize=(5.2 * cols, 3.4 * nrows), squeeze=False)
    for ax, robot in zip(axes.flat, robots):
        for k, method in enumerate(methods):
            cells = sorted((s for s in summary if s["robot"] == robot
                            and s["method"] == method), key=lambda s: s["height"])
            h = np.array([c["height"] for c in cells]) + (k - 1.5) * 0.0006  # dodge
            med = np.array([c["median"] for c in cells])
            err = np.array([[c["median"] - c["ci_low"] for c in cells],
                            [c["ci_high"] - c["median"] for c in cells]])
            ax.errorbar(h, med, yerr=err, marker="o", capsize=3, label=LABELS[method])
        ax.set_title(robot, fontsize=9)
        ax.set_xlabel("obstacle height (m)")
        ax.set_ylabel("reward (eq. 4)")
        ax.axhline(0, color="grey", lw=0.5)
    axes.flat[0].legend(fontsize=7)
    for ax in list(axes.flat)[len(robots):]:
        ax.set_visible(False)
    fig.suptitle(("unseen robots" if case == "unseen" else "robots with a failed joint")
                 + ": median of the kept candidate, 95 % bootstrap CI", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
