"""What choosing among the library's own gaits can reach, and which library gait transfers.

:func:`ceiling_choices` reads each method's kept gait off the ceiling's rollouts (every
library gait on every held-out context); :func:`transfer_choices` each transfer-ranker
design's, :func:`choose_transfer` picks the design on the validation contexts and
:func:`transfer_tests` judges the chosen one on every held-out kind.
"""

from __future__ import annotations

import statistics

import numpy as np
import torch
from tqdm import tqdm

from ..baselines import context_key, marginal_table, retrieve
from ..ga import random_params
from ..robot import Morphology
from ..search import beam_search
from ..transfer import CrossEvaluation
from ..verify import median_reward, verify
from .stats import median_of, paired_tests

#: the methods whose candidates :meth:`PaperStudy.library_ceiling` records, in their order
CEILING_RANKERS = ("retrieval", "graphical_model_gaits")


#: what :func:`ceiling_choices` keeps per held-out context
CEILING_METHODS = ("ga", "best_gait_fresh", "every_gait", "graphical_model_gaits", "retrieval")


def ceiling_choices(rows: list[dict]) -> list[dict]:
    """:meth:`PaperStudy.library_ceiling`'s rollouts as each method's kept gait: its fresh
    rollouts, rows as :meth:`PaperStudy.figure`'s (``chosen`` true, ``phase`` "fresh").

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
    """:meth:`PaperStudy.library_ceiling`'s rows by (robot, height): the cell's rows and its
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
        rows: :meth:`PaperStudy.library_ceiling`'s.
        rankings: design to (robot, height) to the gaits' ``candidate`` indices, best first
            (:meth:`PaperStudy.transfer_ranking`).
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


#: the held-out kinds of the transfer study (:meth:`PaperStudy.transfer_cells`), as the
#: report names them
TRANSFER_KINDS = {"context": "contexts held out one at a time",
                  "height": "heights the library lacks",
                  "robot": "robots the library lacks (leave one morphology out)"}


#: the transfer ranker's rivals (:meth:`PaperStudy.transfer_cell`)
TRANSFER_RIVALS = ("retrieval", "random", "context_free", "ga", "ga_snapped")


def transfer_tests(judged: dict[str, list[dict]], split: dict[tuple, str]) -> list[dict]:
    """:func:`paired_tests` of the transfer ranker against each of :data:`TRANSFER_RIVALS`
    per held-out kind, Holm over the cells of each split (held-out contexts: validation and
    test; the other kinds are all test); each test gets ``held_out`` (the kind) and
    ``split``.

    Args:
        judged: kind to :meth:`PaperStudy.transfer_cell`'s rows of its cells.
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


class LibraryCeiling:
    """The ceiling and transfer studies of one :class:`~dcgait.studies.paper.PaperStudy`
    (its library, model, evaluator, seeds and protocol)."""

    def __init__(self, exp) -> None:
        self.exp = exp

    def library_ceiling(self, key: tuple) -> list[dict]:
        """What any choice among the library's own gaits can reach on a held-out context.

        The context's examples are removed as in the experiment's
        :meth:`~dcgait.studies.paper.PaperStudy.leave_one_context_out`, and every gait of the
        rest is rolled out on the protocol's seeds and on the fresh ones (the held-out
        GA gait on the fresh ones beside them), so that retrieval, the retrained model's
        ranking of the gaits as built (the variant the validation contexts chose) and the
        choice among all of them are answered by the same rollouts (:func:`ceiling_choices`).

        Returns one row per rollout: ``robot``, ``height``, ``candidate`` (the gait's index
        in the rest, -1 for the held-out GA gait), ``phase``, ``seed``, ``reward``, and per
        method of :data:`CEILING_RANKERS` the gait's place among its candidates (-1: not one).
        """
        exp = self.exp
        held, rest, model = exp._without(key)
        robot, height, n = held[0].morphology, held[0].obstacle_height, exp.config.width
        gaits = torch.stack([ex.params_tensor() for ex in rest])
        proposed = {"retrieval": retrieve(rest, model.spec, robot, height, n),
                    "graphical_model_gaits": model.rank(gaits, robot, height, n=n,
                                                        snap=False)[0]}
        places = {m: [int((gaits == p).all(1).nonzero()[0, 0]) for p in params]
                  for m, params in proposed.items()}
        ga = max(held, key=lambda ex: ex.reward).params_tensor()[None]
        every = list(range(len(gaits)))
        rows = []
        for candidates, indices, phase, seeds in (
                (gaits, every, "protocol", exp.seeds), (gaits, every, "fresh", exp.fresh_seeds),
                (ga, [-1], "fresh", exp.fresh_seeds)):
            results, _ = verify(candidates, robot, exp.world(height), exp.evaluator, seeds)
            for index, rs in zip(indices, results, strict=True):
                rows += [{"robot": robot.name, "height": height, "candidate": index,
                          "phase": phase, "seed": r.seed, "reward": r.reward,
                          **{m: places[m].index(index) if index in places[m] else -1
                             for m in CEILING_RANKERS}} for r in rs]
        return rows

    def cross_evaluation(self, progress: bool = True) -> tuple[CrossEvaluation, list[dict]]:
        """Every library gait rolled out in every library context (robot and height, library
        order) on the transfer seeds, which no choice or report uses.

        Returns:
            the :class:`~dcgait.transfer.CrossEvaluation` of their medians, and one row per
            rollout: ``gait`` (library index), ``robot``, ``height``, ``seed``, ``reward``.
        """
        exp = self.exp
        contexts = list(dict.fromkeys((ex.morphology.name, ex.obstacle_height)
                                      for ex in exp.library))
        robots = {ex.morphology.name: ex.morphology for ex in exp.library}
        seeds = exp.plan.transfer(exp.config.transfer_rollouts or exp.config.rollouts)
        medians, rows = [], []
        for name, height in tqdm(contexts, desc="cross-evaluation", disable=not progress):
            results, _ = verify(exp.gaits, robots[name], exp.world(height), exp.evaluator, seeds)
            medians.append([median_reward(rs) for rs in results])
            rows += [{"gait": g, "robot": name, "height": height, "seed": r.seed,
                      "reward": r.reward} for g, rs in enumerate(results) for r in rs]
        cross = CrossEvaluation(tuple(robots[n] for n, _ in contexts),
                                torch.tensor([h for _, h in contexts], dtype=torch.float64),
                                torch.tensor(medians, dtype=torch.float64).T)
        return cross, rows

    def transfer_designs(self) -> list[tuple[float, float, int]]:
        """Every ``(height_scale, length_scale, candidates)`` of the config, in grid order."""
        exp = self.exp
        c = exp.config
        return [(h, s, k) for h in c.transfer_height_scales for s in c.transfer_length_scales
                for k in c.top_gaits]

    def transfer_ranking(self, cross: CrossEvaluation, key: tuple, height_scale: float,
                         length_scale: float) -> list[int]:
        """For held-out context ``key``: the rest of the library's gaits (their indices in
        the rest, as :meth:`library_ceiling`'s ``candidate``) by the reward the transfer
        regression predicts from every other context, best first."""
        exp = self.exp
        left_out = [context_key(ex) == key for ex in exp.library]
        held = exp.library[left_out.index(True)]
        rest = [i for i, out in enumerate(left_out) if not out]
        return [rest.index(g) for g in self._transfer_order(
            cross, held.morphology, held.obstacle_height, height_scale, length_scale, left_out)]

    def _transfer_order(self, cross: CrossEvaluation, robot: Morphology, height: float,
                        height_scale: float, length_scale: float, left_out: list[bool]
                        ) -> list[int]:
        """The library indices of the examples not ``left_out``, by the transfer ranker's
        predicted reward, best first; contexts that only left-out examples were learned for
        are left out of the regression too."""
        exp = self.exp
        rest = {(ex.morphology.name, ex.obstacle_height)
                for ex, out in zip(exp.library, left_out) if not out}
        gone = {(ex.morphology.name, ex.obstacle_height)
                for ex, out in zip(exp.library, left_out) if out} - rest
        return cross.rank(robot, height, height_scale, length_scale,
                          torch.tensor([c not in gone for c in cross.contexts]),
                          [i for i, out in enumerate(left_out) if not out])

    def transfer_cells(self, kind: str) -> list[tuple]:
        """The cells of one held-out kind of the transfer study, each ``(robot, height,
        left_out, random, ga)``: which library examples neither the ranker nor a rival may
        use (``left_out``, one bool each), and the random and GA candidates, drawn as the
        study of that kind draws them (so their rollouts are that study's).

        Kinds (of the experiment :class:`~dcgait.studies.paper.PaperStudy`): ``"context"``
        (its ``held_out_contexts``, as its ``leave_one_context_out``), ``"height"`` (every
        robot of the config at its ``lacking_heights``, as the ``heights`` stage's Figs. 5-6)
        and ``"robot"`` (every library robot at its ``generalization_heights``, as its
        ``leave_one_morphology_out``).
        """
        exp = self.exp
        c, n = exp.config, exp.config.width
        bounds = {"low": exp.random_low, "high": exp.random_high}
        cells = []
        if kind == "context":
            for key in exp.held_out_contexts():
                left_out = [context_key(ex) == key for ex in exp.library]
                held = [ex for ex, out in zip(exp.library, left_out) if out]
                cells.append((held[0].morphology, held[0].obstacle_height, left_out,
                              random_params(n, exp.plan.held_out_context_generator(),
                                            symmetric=True, **bounds),
                              max(held, key=lambda ex: ex.reward).params_tensor()[None]))
        elif kind == "height":
            for name in c.robots:
                robot = Morphology.preset(name)
                for h_index, height in enumerate(c.lacking_heights):
                    generator = exp.plan.cell_generator(h_index, c.methods().index("random"))
                    cells.append((robot, height, [False] * len(exp.library),
                                  random_params(n, generator, symmetric=True, **bounds),
                                  exp.ga_gait(robot, height).params_tensor()[None]))
        elif kind == "robot":
            robots = {ex.morphology.name: ex.morphology for ex in exp.library}
            for name in sorted(robots):
                for h_index, height in enumerate(c.generalization_heights):
                    cells.append((robots[name], height,
                                  [ex.morphology.name == name for ex in exp.library],
                                  random_params(n, exp.plan.held_out_robot_generator(h_index),
                                                **bounds),
                                  exp.ga_gait(robots[name], height).params_tensor()[None]))
        else:
            raise ValueError(f"transfer kind={kind!r}: use context, height or robot")
        return cells

    def transfer_cell(self, cross: CrossEvaluation, design: tuple[float, float, int],
                      robot: Morphology, height: float, left_out: list[bool],
                      random: torch.Tensor, ga: torch.Tensor) -> list[dict]:
        """The transfer ranker's top gaits (``design``'s) beside random, retrieval, the
        context-free model, the GA gait and it on the grid, for one cell of
        :meth:`transfer_cells`: each chosen on the protocol's rollouts and judged on fresh
        ones (rows as the experiment's ``figure``'s). Neither the ranker nor retrieval nor the
        context-free model sees a ``left_out`` example, nor the ranker a context that only
        left-out examples were learned for."""
        exp = self.exp
        height_scale, length_scale, top = design
        n = exp.config.width
        rest = [ex for ex, out in zip(exp.library, left_out) if not out]
        order = self._transfer_order(cross, robot, height, height_scale, length_scale,
                                     left_out)
        discretization = exp.model.discretization
        levels, _ = beam_search(marginal_table(rest, discretization), n)
        proposals = {"transfer": exp.gaits[order[:top]], "random": random,
                     "retrieval": retrieve(rest, exp.model.spec, robot, height, n),
                     "context_free": discretization.to_values(levels).double(),
                     "ga": ga, "ga_snapped": discretization.snap(ga[0])[None]}
        rows = []
        for method, params in proposals.items():
            rows += exp._judge(method, robot.name, robot, height, params)
        return rows
