"""The adaptation study: a damaged robot's gait recovered in a few trials, arm against arm.

Cells are the conditions of a damage set (:func:`dcgait.robot.damage_set`) on flat ground.
In each, every arm adapts a gait ``runs`` independent times (its own rollout seeds) within one
budget of ``trials`` rollouts on the damaged robot; its recommended gait after each of
``checkpoints`` trials is judged on ``fresh_rollouts`` rollouts on seeds no arm used, the same
seeds for every arm and cell (the judgement is cached per cell and gait: recommendations
repeat). The arms:

========== =================================================================================
dcgait      the Bayesian optimization of :class:`dcgait.adapt.Adaptation` with the design
            (prior, rollouts per trial, the weight of :class:`~dcgait.adapt.UnloadedPrior`,
            the first trial) that the validation cells choose among ``designs``
            (the priors: ``learned``, a GP of reward on gait and context fitted on the
            library and the intact map; ``learned_library``, the same GP over the map's
            gaits and retrieval's; ``damage``, :class:`~dcgait.adapt.DamagePrior`
            learned from the map's offline rollouts on the other damages of the set, never
            on the cell's own damage or its mirror image)
ite         Intelligent Trial and Error: :class:`~dcgait.adapt.ITEPrior` over the repertoire,
            no refinement (``local_weight=0``, ``refine=0``), kappa 0.05, its stop at 0.9
retrieval   :class:`~dcgait.adapt.RetrievalPrior` (nearest library contexts) + dcgait's BO
random      uniform gaits (:func:`dcgait.ga.random_params`); the best trial is recommended
cma         CMA-ES (``cma``) from the pre-damage gait in the unit cube of the parameters
pre_damage  the intact robot's best gait, unchanged (no trial changes it)
paper       the paper's protocol in the same budget: the factor graph's first 8 beams for the
            robot's context (damage included), each rolled out ``trials // 8`` times in
            turn; the beam of the best median so far is recommended
========== =================================================================================

The reference of a robot is its intact best gait: the best (by median on ``reference_rollouts``
selection seeds) of the library's flat-ground gaits of that robot and the repertoire's best
elite, judged on the fresh seeds on the intact robot. A cell's *recovered fraction* is an
arm's fresh median on the damaged robot over that reference's fresh median.

The effect of dcgait against a rival in one cell is the mean over runs of dcgait's fresh
median minus the mean over runs of the rival's (runs are independent, not paired); across the
test cells it is :func:`dcgait.studies.stats.effect` of those per-cell effects (bootstrap CI
over cells, Wilcoxon across cells, MDE).

Resumable: every (cell, arm, run) record, with the judgements of its recommendations, is
written atomically to ``checkpoint.json`` as it completes; a stopped run repeats nothing done.
"""

from __future__ import annotations

import hashlib
import json
import math
import statistics
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np
import torch

from .._io import atomic_write_csv, atomic_write_text
from ..adapt import (
    Adaptation,
    DamagePrior,
    ITEPrior,
    KernelRewardModel,
    LearnedPrior,
    RetrievalPrior,
    StridePrior,
    UnloadedPrior,
    context_vector,
    mirror_condition,
)
from ..robot import Morphology, damage_set
from ..sim import Terrain
from ._trials import CMASearch, RandomSearch, TrialLog
from .adapt_config import (
    ARMS,
    CLAIM_TRIALS,
    DESIGN_OPTIONS,
    DESIGN_OVERRIDES,
    FRESH_SEEDS,
    PAPER_BEAMS,
    REFERENCE_SEEDS,
    AdaptStudyConfig,
)

__all__ = ["ARMS", "AdaptStudy", "AdaptStudyConfig", "condition_kind"]

def condition_kind(robot: Morphology) -> str:
    """``single leg`` / ``two legs`` (missing) or ``other`` (a short, unpowered or locked
    link)."""
    missing = sum(1 for f in robot.faults if str(f).endswith(":missing"))
    return {1: "single leg", 2: "two legs"}.get(missing, "other") \
        if missing == len(robot.faults) else "other"


def gait_key(params: torch.Tensor) -> str:
    return hashlib.sha256(params.to(torch.float64).numpy().tobytes()).hexdigest()[:16]


@dataclass(frozen=True)
class Cell:
    index: int
    name: str  # <preset>_<condition>
    preset: str
    condition: str
    robot: Morphology
    split: str  # validation | test
    kind: str
    height: float = 0.0  # the obstacle height of the cell's terrain (metres)


class AdaptStudy:
    """The study (see the module's docstring).

    Attributes:
        DESIGN_SEED_INDEX: the seed block of dcgait's first design (:meth:`trial_seeds`):
            after the arms the study runs (the damage study's six), fixed, so an arm
            appended to :data:`ARMS` moves no design's seeds and a rerun repeats the
            committed trials.
        CHOICE_TRIALS: the trial counts whose recommendations score a design on the
            validation cells (those the study's claims are made at).

    Args:
        config: an :class:`AdaptStudyConfig`.
        evaluator: a :class:`dcgait.evaluators.Evaluator` (one core: ``serial``).
        libraries: the library gaits (retrieval, the learned prior's data, the reference).
        maps: preset -> :class:`dcgait.adapt.GaitMap`, the intact robot's repertoire.
        damage_rollouts: preset -> :class:`dcgait.adapt.DamageRollouts` of that map (the
            ``damage`` prior's data; a design with that prior needs its robots').
        spec: the :class:`dcgait.features.FeatureSpec` of retrieval's context distance.
        out: the output folder (checkpoint, rows, report, figure).
        provenance: recorded in ``provenance.json``.
        log: a ``print``-like callable.
        paper_model: the :class:`~dcgait.factor_graph.FactorGraph` the ``paper`` arm
            searches (the expanded model: its features hold the damage).
    """

    DESIGN_SEED_INDEX = 6
    CHOICE_TRIALS = CLAIM_TRIALS

    def __init__(self, config: AdaptStudyConfig, evaluator, libraries, maps: dict, spec,
                 out: Path | str, provenance: dict | None = None,
                 log: Callable[[str], None] = print, behavior: str = "walk",
                 damage_rollouts: dict | None = None, paper_model=None) -> None:
        self.c, self.ev, self.libraries, self.maps, self.spec = config, evaluator, libraries, \
            maps, spec
        self.out, self.log, self.behavior = Path(out), log, behavior
        self.provenance = provenance or {}
        self.world = Terrain()
        self.cells = self._cells()
        self.path = self.out / "checkpoint.json"
        self.state = self._load()
        self._models: dict[str, KernelRewardModel] = {}
        self.damage_rollouts = dict(damage_rollouts or {})
        self._damage_priors: dict[str, DamagePrior] = {}
        needs = [p for p in self.c.robots if p not in self.damage_rollouts and any(
            d["prior"] == "damage" for d in self.c.designs.values())]
        if needs:
            raise ValueError(f"damage_rollouts.{needs[0]}: a design's prior is damage but no "
                             f"damage rollouts of {needs[0]}'s map were given; dcgait "
                             f"damage-rollouts preset={needs[0]}")
        if "paper" in self.c.arms and paper_model is None:
            raise ValueError("adapt_study.arms: the paper arm needs a factor graph to search "
                             "(paper_model); drop paper from the arms or give one")
        self.paper_model = paper_model
        self._paper_beams: dict[str, torch.Tensor] = {}
        self.rollouts = 0  # done by this process
        #: cell name -> the damage ceiling's fresh median there (:mod:`.damage_ceiling`),
        #: which the report sets beside the arms; empty: none known
        self.ceilings: dict[str, float] = {}
        #: cell name -> the GA from scratch's fresh median there (``scripts/damage_ga.py``)
        self.ga_ceilings: dict[str, float] = {}

    # -- set-up -----------------------------------------------------------------------

    def _cells(self) -> list[Cell]:
        known = damage_set(self.c.damage_set)
        names = {name: robot for name, robot in known}
        for key in ("conditions", "validation"):
            bad = [x for x in getattr(self.c, key) if not any(
                n.endswith("_" + x) for n in names)]
            if bad:
                raise ValueError(f"adapt_study.{key}: no condition {bad[0]!r} in damage set "
                                 f"{self.c.damage_set}")
        cells = []
        for preset in self.c.robots:
            for name, robot in known:
                if not name.startswith(preset + "_"):
                    continue
                condition = name[len(preset) + 1:]
                if self.c.conditions and condition not in self.c.conditions:
                    continue
                split = "validation" if condition in self.c.validation else "test"
                cells.append(Cell(len(cells), name, preset, condition, robot, split,
                                  condition_kind(robot)))
        if not cells:
            raise ValueError(f"adapt_study.robots={self.c.robots}: no cell of damage set "
                             f"{self.c.damage_set}")
        return cells

    def _load(self) -> dict:
        config = asdict(self.c)
        if self.path.is_file():
            state = json.loads(self.path.read_text())
            old = state.get("config", {})
            changed = sorted(k for k in config if old.get(k) != config[k]
                             and not self._grows(k, old.get(k), config[k]))
            if changed:
                raise ValueError(f"{self.path}: written by another configuration (differs in "
                                 f"{', '.join(changed)}); use another out or delete it")
            state["config"] = config  # more robots or runs: the done records still hold
            return state
        return {"config": config, "references": {}, "choice": None, "gaits": {},
                "judged": {}, "records": {}, "seconds": 0.0}

    @staticmethod
    def _grows(key: str, old, new) -> bool:
        """A study may be extended: robots appended (their cells come after the done ones,
        so no cell's seeds move), arms appended, more runs, or designs appended (dcgait's
        design is then chosen again, over all of them); ``fixed_design`` may change
        (dcgait's records are kept per design, and retrieval's are redone where its BO's
        spec changed)."""
        if key == "fixed_design":
            return True
        if key in ("robots", "arms"):
            return isinstance(old, list) and new[:len(old)] == old
        if key == "designs":
            return isinstance(old, dict) and list(new)[:len(old)] == list(old) and all(
                new[k] == v for k, v in old.items())
        return key == "runs" and isinstance(old, int) and new >= old

    def _save(self) -> None:
        atomic_write_text(self.path, json.dumps(self.state) + "\n")

    # -- rollouts -----------------------------------------------------------------------

    def fresh_seeds(self) -> list[int]:
        return [self.c.seed + FRESH_SEEDS + i for i in range(self.c.fresh_rollouts)]

    def terrain(self, cell: Cell) -> Terrain:
        """The terrain of ``cell``: the study's, at the cell's obstacle height."""
        return replace(self.world, obstacle_height=cell.height)

    def _evaluate(self, robot: Morphology, params: torch.Tensor, seeds: list[int],
                  world: Terrain | None = None):
        self.rollouts += len(seeds)
        return self.ev.evaluate(robot, world or self.world, params, seeds)

    def judge(self, where: str, robot: Morphology, params: torch.Tensor,
              world: Terrain | None = None) -> str:
        """Judge ``params`` on the fresh seeds in ``where`` (a cell's name) on ``world``
        (default: the study's flat terrain), cached; its key."""
        key = gait_key(params)
        self.state["gaits"].setdefault(key, params.tolist())
        slot = f"{where}|{key}"
        if slot not in self.state["judged"]:
            seeds = self.fresh_seeds()
            results = self._evaluate(robot, params.expand(len(seeds), -1), seeds, world)
            self.state["judged"][slot] = {"reward": [r.reward for r in results],
                                          "y_dist": [r.y_dist for r in results]}
        return key

    def reference(self, preset: str) -> dict:
        """The intact robot's best gait: chosen on selection seeds, judged on fresh ones."""
        if preset in self.state["references"]:
            return self.state["references"][preset]
        started = time.monotonic()
        intact = next(c.robot.intact for c in self.cells if c.preset == preset)
        candidates = [(ex.id, ex.params_tensor().to(torch.float64)) for ex in self.libraries
                      if ex.morphology.name == preset and ex.obstacle_height == 0
                      and not ex.morphology.faults and ex.behavior == self.behavior]
        gait_map = self.maps[preset]
        best = int(gait_map.rewards.argmax())
        candidates.append((f"repertoire elite {best}", gait_map.params[best].to(torch.float64)))
        seeds = [self.c.seed + REFERENCE_SEEDS + i for i in range(self.c.reference_rollouts)]
        medians = {}
        for label, params in candidates:
            results = self._evaluate(intact, params.expand(len(seeds), -1), seeds)
            medians[label] = statistics.median(r.reward for r in results)
        label = max(medians, key=medians.get)
        params = dict(candidates)[label]
        key = self.judge(f"{preset}_intact", intact, params)
        fresh = self.state["judged"][f"{preset}_intact|{key}"]["reward"]
        ref = {"label": label, "gait": key, "selection_medians": medians,
               "fresh_median": statistics.median(fresh)}
        self.state["references"][preset] = ref
        self.state["seconds"] += time.monotonic() - started
        self._save()
        self.log(f"{preset}: intact reference {label} (selection medians "
                 + ", ".join(f"{k} {v:.3f}" for k, v in medians.items())
                 + f"), fresh median {ref['fresh_median']:.3f}")
        return ref

    def start_gait(self, cell: Cell) -> tuple[torch.Tensor, str]:
        """The gait the robot walks with before any trial, and its label: the intact
        robot's reference gait (what CMA-ES starts from and ``pre_damage`` keeps)."""
        key = self.state["references"][cell.preset]["gait"]
        return torch.tensor(self.state["gaits"][key], dtype=torch.float64), "pre-damage gait"

    def _prepare_study(self) -> None:
        """Every preset's intact reference, before any arm runs."""
        for preset in dict.fromkeys(c.preset for c in self.cells):
            self.reference(preset)

    def prepare(self, cell: Cell) -> None:
        """What a cell needs before its first arm runs (here: nothing; every reference is
        made first)."""

    # -- arms ---------------------------------------------------------------------------

    def _learned_model(self, preset: str) -> KernelRewardModel:
        if preset not in self._models:
            self._models[preset] = KernelRewardModel.offline(
                self.libraries, self.maps[preset],
                context_vector(Morphology.preset(preset), 0.0), seed=self.c.seed)
        return self._models[preset]

    def _damage_prior(self, cell: Cell) -> DamagePrior:
        if cell.name not in self._damage_priors:
            self._damage_priors[cell.name] = DamagePrior(
                self.maps[cell.preset], self.damage_rollouts[cell.preset],
                cell.robot.missing_legs,
                exclude=(cell.condition, mirror_condition(cell.condition)), seed=self.c.seed)
        return self._damage_priors[cell.name]

    def _prior(self, name: str, cell: Cell, unload: float = 0.0, stride: float = 1.0):
        prior = self._base_prior(name, cell, unload)
        return prior if stride == 1 else StridePrior(prior, stride)

    def _base_prior(self, name: str, cell: Cell, unload: float):
        gait_map = self.maps[cell.preset]
        if name == "damage":
            return self._damage_prior(cell)
        if name == "retrieval":
            return RetrievalPrior.from_library(self.libraries, self.spec, cell.robot,
                                               cell.height, self.c.retrieved, self.behavior)
        context = context_vector(cell.robot, cell.height)
        if name == "ite":
            prior = ITEPrior(gait_map.params, gait_map.descriptors, gait_map.rewards)
        else:
            near = RetrievalPrior.from_library(
                self.libraries, self.spec, cell.robot, cell.height, self.c.retrieved,
                self.behavior).candidates() if name == "learned_library" else None
            prior = LearnedPrior.over_map(gait_map, self._learned_model(cell.preset), context,
                                          near)
        if unload and any(cell.robot.missing_legs):
            prior = UnloadedPrior(prior, gait_map.descriptors, cell.robot.missing_legs, unload)
        return prior

    def arm_spec(self, arm: str) -> dict:
        """What an arm (or a design ``design:<name>``) runs."""
        if arm.startswith("design:"):
            d = self.c.designs[arm.split(":", 1)[1]]
            return {"kind": "bo", "prior": d["prior"], "rollouts": d["rollouts"],
                    "stop": None, **{k: d.get(k, getattr(self.c, k)) for k in DESIGN_OVERRIDES},
                    **{k: d.get(k, default) for k, default in DESIGN_OPTIONS.items()},
                    **({"hold": d["hold"]} if "hold" in d else {})}
        if arm == "dcgait":
            return self.arm_spec(f"design:{self.state['choice']['design']}")
        if arm == "retrieval":
            return {**self.arm_spec("dcgait"), "prior": "retrieval"}
        if arm == "ite":
            return {"kind": "bo", "prior": "ite", "rollouts": 1, "stop": self.c.ite_stop_ratio,
                    "noise_sd": self.c.noise_sd, "kappa": self.c.kappa, "local_weight": 0.0,
                    **DESIGN_OPTIONS}
        if arm == "paper":
            return {"kind": "paper", "rollouts": 1, "beams": PAPER_BEAMS}
        return {"kind": arm, "rollouts": 1}

    def _arm_index(self, arm: str) -> int:
        """The block of an arm's trial seeds: its place in :data:`ARMS`; design ``k``'s
        ``DESIGN_SEED_INDEX + k``."""
        if arm.startswith("design:"):
            return self.DESIGN_SEED_INDEX + list(self.c.designs).index(arm.split(":", 1)[1])
        return ARMS.index(arm)

    def trial_seeds(self, cell: Cell, arm: str, run: int, n: int) -> list[int]:
        base = self.c.seed + 100_000 * cell.index + 10_000 * self._arm_index(arm) + 1_000 * run
        return [base + j for j in range(n)]

    def run_arm(self, cell: Cell, arm: str, run: int) -> dict:
        """One run of ``arm`` in ``cell``: its trials and, per checkpoint, the recommended
        gait's key (judged) and the trials it had used."""
        spec, seeds = self.arm_spec(arm), self.trial_seeds(cell, arm, run, self.c.trials)
        pre, pre_label = self.start_gait(cell)
        world = self.terrain(cell)
        log = TrialLog(self.c.checkpoints, self.c.trials, spec["rollouts"])
        if spec["kind"] in ("pre_damage", "nearest"):
            for t in self.c.checkpoints:
                log.recommended[str(t)] = {"params": pre, "label": pre_label, "used": 0}
        elif spec["kind"] == "bo":
            self._run_bo(cell, spec, seeds, (pre, pre_label), log)
        elif spec["kind"] == "paper":
            self._run_paper(cell, spec["beams"], seeds, log)
        else:
            search = RandomSearch(self.c.trials, seeds[0]) if spec["kind"] == "random" \
                else CMASearch(pre, self.c.cma_sigma, seeds[0])
            best = (-math.inf, None, "")
            for j in range(self.c.trials):
                params = search.ask().to(torch.float64)
                result = self._evaluate(cell.robot, params.unsqueeze(0), [seeds[j]], world)[0]
                search.tell(result.reward)
                log.trials.append({"reward": result.reward, "source": spec["kind"],
                                   "label": f"{spec['kind']} {j + 1}", "rollouts": 1})
                if result.reward > best[0]:
                    best = (result.reward, params, f"{spec['kind']} trial {j + 1}")
                log.mark(best[1], best[2])
        out = {}
        for t, rec in log.recommended.items():
            key = self.judge(cell.name, cell.robot, rec["params"], world)
            out[t] = {"gait": key, "label": rec["label"], "used": rec["used"]}
        return {"trials": log.trials, "recommended": out}

    def _run_bo(self, cell: Cell, spec: dict, seeds: list[int],
                start: tuple[torch.Tensor, str], log: TrialLog) -> None:
        """The BO arms' trials: :class:`~dcgait.adapt.Adaptation` over the spec's prior,
        ``spec["rollouts"]`` rollouts a trial; the first is the start gait's (``start``:
        :meth:`start_gait`) if the spec's ``first`` is ``pre_damage`` or ``start``, and with
        ``start`` that gait is also the recommendation before any trial."""
        r = spec["rollouts"]
        loop = Adaptation(self._prior(spec["prior"], cell, spec["unload"], spec["stride"]),
                          noise_sd=spec["noise_sd"] / math.sqrt(r), kappa=spec["kappa"],
                          local_weight=spec["local_weight"],
                          refine=self.c.refine if spec["local_weight"] > 0 else 0,
                          refine_sd=self.c.refine_sd, stop_ratio=spec["stop"],
                          max_trials=self.c.trials // r,
                          recommend=spec.get("recommend", "mean"),
                          hold=spec.get("hold", 0.0), seed=seeds[0])
        first = spec.get("first", "prior")
        log.mark(*(start if first == "start" else (loop.best().params, loop.best().label)))
        while log.used + r <= self.c.trials and not loop.done:
            gait = start[0] if first != "prior" and not log.trials else loop.ask()
            params = gait if isinstance(gait, torch.Tensor) else gait.params
            at = log.used
            rs = self.ev.evaluate_descriptors(cell.robot, self.terrain(cell),
                                              params.expand(r, -1), seeds[at:at + r])
            self.rollouts += r
            reward = float(rs[0].mean())
            told = loop.tell(gait, reward, rs[1].mean(0)).gait
            log.trials.append({"reward": reward, "source": told.source, "label": told.label,
                               "rollouts": r})
            log.stopped = loop.done
            best = loop.best()
            log.mark(best.params, best.label)

    def _run_paper(self, cell: Cell, width: int, seeds: list[int], log: TrialLog) -> None:
        """The paper's protocol within the budget: the ``width`` first beams of
        :attr:`paper_model` for the cell's robot and height, each rolled out ``trials //
        width`` times (at least once) in beam order; the beam of the best median so far is the
        recommendation (the paper's 8 x 8 keeps the best median of 8)."""
        if cell.name not in self._paper_beams:
            self._paper_beams[cell.name] = self.paper_model.beams(
                cell.robot, cell.height, self.behavior, width=width)[1].to(torch.float64)
        beams = self._paper_beams[cell.name]
        per = max(self.c.trials // len(beams), 1)
        rewards: list[list[float]] = [[] for _ in beams]
        world = self.terrain(cell)
        for j in range(min(len(beams) * per, self.c.trials)):
            b = j // per
            reward = self._evaluate(cell.robot, beams[b].unsqueeze(0), [seeds[j]], world)[0].reward
            rewards[b].append(reward)
            log.trials.append({"reward": reward, "source": "paper", "label": f"beam {b + 1}",
                               "rollouts": 1})
            best = max((k for k in range(len(beams)) if rewards[k]),
                       key=lambda k: statistics.median(rewards[k]))
            log.mark(beams[best], f"paper beam {best + 1}")

    # -- the study ----------------------------------------------------------------------

    def _current_spec(self, slot: str) -> dict | None:
        """What the arm of a record's slot (``cell|arm|run``) runs now; None if it is not
        one of this study's."""
        arm = slot.split("|")[1]
        try:
            return self.arm_spec(arm)
        except (KeyError, TypeError):
            return None

    def _record(self, cell: Cell, arm: str, run: int) -> dict:
        slot = f"{cell.name}|{arm}|{run}"
        spec = self.arm_spec(arm)
        if self.state["records"].get(slot, {}).get("spec", spec) != spec:
            del self.state["records"][slot]  # its arm runs otherwise now (retrieval: the BO)
        if slot not in self.state["records"]:
            self.prepare(cell)
            started = time.monotonic()
            before = self.rollouts
            record = self.run_arm(cell, arm, run)
            record["spec"] = spec
            record["seconds"] = time.monotonic() - started
            record["rollouts"] = self.rollouts - before
            self.state["records"][slot] = record
            self.state["seconds"] += record["seconds"]
            self._save()
            med = {t: statistics.median(self.state["judged"][f"{cell.name}|{v['gait']}"]
                                        ["reward"]) for t, v in record["recommended"].items()}
            self.log(f"{cell.name} {arm} run {run}: fresh median by trials "
                     + " ".join(f"{t}:{m:.3f}" for t, m in med.items())
                     + f" ({record['rollouts']} rollouts, {record['seconds']:.0f} s)")
        return self.state["records"][slot]

    def choose_design(self) -> dict:
        """dcgait's design: the highest mean fresh median over validation cells, runs and the
        claim trial counts (without validation cells: ``fixed_design``, else the first
        design). Made again when designs, validation cells or the fixed design change; more
        runs later extend the arms, not the choice."""
        choice = self.state["choice"]
        validation = [c for c in self.cells if c.split == "validation"]
        if validation and self.c.fixed_design is not None:
            raise ValueError(f"adapt_study.fixed_design={self.c.fixed_design!r}: the study has "
                             f"validation cells, which choose the design; set it to null")
        fixed = self.c.fixed_design or next(iter(self.c.designs))
        if choice is not None and list(choice["scores"]) == list(self.c.designs) and \
                choice["cells"] == [c.name for c in validation] and (
                    validation or choice["design"] == fixed):
            return choice
        scores = {}
        at = [t for t in self.CHOICE_TRIALS if t in self.c.checkpoints] or self.c.checkpoints[-1:]
        for design in self.c.designs:
            values = []
            for cell in validation:
                for run in range(self.c.runs):
                    rec = self._record(cell, f"design:{design}", run)
                    values += [self.median(cell.name, rec["recommended"][str(t)]["gait"])
                               for t in at]
            scores[design] = float(np.mean(values)) if values else math.nan
        design = max(scores, key=lambda d: scores[d]) if validation else fixed
        self.state["choice"] = {"design": design, "scores": scores, "at": at,
                                "cells": [c.name for c in validation], "runs": self.c.runs}
        self._save()
        self.log(f"dcgait's design: {design} (validation scores "
                 + ", ".join(f"{k} {v:.3f}" for k, v in scores.items()) + ")")
        return self.state["choice"]

    def arms_of(self, cell: Cell) -> list[str]:
        """The arms run in ``cell``: every one."""
        return list(self.c.arms)

    def median(self, where: str, key: str) -> float:
        return statistics.median(self.state["judged"][f"{where}|{key}"]["reward"])

    def records(self, cell: Cell, arm: str) -> list[dict]:
        """The runs of ``arm`` in ``cell`` (dcgait: its chosen design's records)."""
        arm = self.record_arm(arm)
        return [self.state["records"][f"{cell.name}|{arm}|{r}"] for r in range(self.c.runs)
                if f"{cell.name}|{arm}|{r}" in self.state["records"]]

    def record_arm(self, arm: str) -> str:
        """The name an arm's records are kept under (dcgait: its chosen design's)."""
        if arm == "dcgait" and self.state["choice"]:
            return f"design:{self.state['choice']['design']}"
        return arm

    def run(self, after_cell: Callable[[], None] | None = None,
            part: tuple[int, int] = (0, 1)) -> dict:
        """Run what is not yet done (references, validation, every arm in every cell, in
        cell order); ``after_cell`` is called after each cell (e.g. to rewrite the report).
        ``part=(i, n)`` runs only the cells whose index is ``i`` modulo ``n``: ``n``
        processes, each with its own ``out``, share the cells (:meth:`absorb` joins them)."""
        # what this invocation ran with (data files' digests, code): report_only rewrites
        # provenance.json later, and the files may change by then
        self.state.setdefault("invocations", []).append(
            {k: v for k, v in self.provenance.items() if k != "config"}
            | {"records_before": len(self.state["records"]),
               "maps": {p: {"elites": len(m), "best": float(m.rewards.max())}
                        for p, m in self.maps.items()}})
        self._save()
        self._prepare_study()
        if "dcgait" in self.c.arms or "retrieval" in self.c.arms:
            self.choose_design()
        for cell in self.cells:
            if cell.index % part[1] != part[0]:
                continue
            for arm in self.arms_of(cell):
                for run in range(self.c.runs):
                    self._record(cell, self.record_arm(arm), run)
            if after_cell:
                after_cell()
        return self.state

    def absorb(self, path: Path | str) -> int:
        """Join the work of another run of this configuration (its ``checkpoint.json``, e.g.
        a ``part`` run in parallel) into this one's; the number of records taken."""
        other = json.loads(Path(path).read_text())
        if other.get("config") != self.state["config"]:
            raise ValueError(f"merge: {path} was written by another configuration")
        if other.get("choice") and self.state["choice"] and \
                other["choice"]["design"] != self.state["choice"]["design"]:
            raise ValueError(f"merge: {path} chose another design")
        for key in ("references", "gaits", "judged"):
            self.state[key] = {**other[key], **self.state[key]}
        self.state["choice"] = self.state["choice"] or other.get("choice")
        # a record both hold is this run's, unless only the other's was run as its arm runs
        # now (a part that redid its cells' records after a design change)
        records, taken = self.state["records"], 0
        for slot, record in other["records"].items():
            held = records.get(slot)
            if held is None or (held.get("spec") != record.get("spec")
                                and record.get("spec") == self._current_spec(slot)):
                records[slot], taken = record, taken + 1
        mine = self.state.setdefault("invocations", [])
        mine += [i for i in other.get("invocations", []) if i not in mine]
        # the other run's study time, once however often it is absorbed
        self.state.setdefault("absorbed", {})[Path(path).resolve().parent.name] = \
            other["seconds"]
        self._save()
        return taken

    # -- rows ---------------------------------------------------------------------------

    def rows(self) -> list[dict]:
        """Every fresh rollout of every judged recommendation, in the studies' row shape
        (``method, robot, height, phase, chosen, seed, reward``) with the run and trials."""
        seeds = self.fresh_seeds()
        rows = self._reference_rows(seeds)
        for cell in self.cells:
            arms = list(self.c.arms) + ([f"design:{d}" for d in self.c.designs]
                                        if cell.split == "validation" else [])
            for arm in arms:
                for run, record in enumerate(self.records(cell, arm)):
                    for t, rec in record["recommended"].items():
                        j = self.state["judged"][f"{cell.name}|{rec['gait']}"]
                        for s, r, y in zip(seeds, j["reward"], j["y_dist"]):
                            rows.append({"method": arm, "robot": cell.name,
                                         "preset": cell.preset, "condition": cell.condition,
                                         "kind": cell.kind, "split": cell.split,
                                         "height": cell.height, "phase": "fresh",
                                         "chosen": True,
                                         "run": run, "trials": int(t), "used": rec["used"],
                                         "gait": rec["gait"], "label": rec["label"],
                                         "seed": s, "reward": r, "y_dist": y})
        return rows

    def _reference_rows(self, seeds: list[int]) -> list[dict]:
        """The fresh rollouts of every preset's intact reference."""
        rows = []
        for preset, ref in self.state["references"].items():
            j = self.state["judged"][f"{preset}_intact|{ref['gait']}"]
            for s, r, y in zip(seeds, j["reward"], j["y_dist"]):
                rows.append({"method": "intact_reference", "robot": f"{preset}_intact",
                             "preset": preset, "condition": "intact", "kind": "intact",
                             "split": "", "height": 0.0, "phase": "fresh", "chosen": True,
                             "run": 0, "trials": 0, "used": 0, "gait": ref["gait"],
                             "label": ref["label"], "seed": s, "reward": r, "y_dist": y})
        return rows

    def write(self) -> dict:
        """Rows CSV, report.md, adapt.png and provenance.json in ``out``; the summary."""
        from .adapt_report import write_report

        return self._write(write_report)

    def _write(self, report: Callable) -> dict:
        rows = self.rows()
        path = self.out / "rollouts.csv"
        if rows:
            atomic_write_csv(path, rows)
        summary = report(self, rows)
        atomic_write_text(self.out / "provenance.json", json.dumps(
            {**self.provenance, "study_seconds": self.state["seconds"],
             "records": len(self.state["records"]),
             "invocations": self.state.get("invocations", []),
             "judged_gaits": len(self.state["judged"])}, indent=1) + "\n")
        return summary
