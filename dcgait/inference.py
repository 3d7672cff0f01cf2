"""Online inference: proposals from the model and from the library, judged by the same rollouts.

The paper verifies the factor graph's ``width`` beams on 8 rollouts each and keeps the best
median. A model whose beams fail in a context (a flat table, one broken gait eight times)
then answers worse than re-using the library, so the default proposal set puts the library's
nearest gaits (:func:`dcgait.baselines.nearest_examples`, the retrieval baseline) beside the
beams; rollouts, not the model, decide between them. Every proposal carries where it came
from.

A :class:`ProposalPlan` says how many proposals of each source there are and how rollouts
judge them: with more proposals than beams they are screened in two rounds
(:func:`dcgait.verify.screen`: ``proposals x screen_rollouts``, the ``keep`` best x
``rollouts`` more), else every one is rolled out ``rollouts`` times (the paper's
:func:`dcgait.verify.verify`). With ``incumbent`` the nearest library gait always reaches the
second round and is replaced only by a finalist with a higher median over the second round's
rollouts, which did not select it: choosing the best of 16 by rollouts that also selected it
is optimistic, and so chose gaits worse than the nearest library gait on fresh rollouts
(``scripts/infer_study.py``: ``results/infer/without_incumbent`` against ``results/infer``).
Seeds come from the :class:`dcgait.seeds.SeedPlan` of ``seed``, so the
fresh seeds of a later check (``SeedPlan(seed).fresh``) are apart from the job's.

Example:
    >>> plan = ProposalPlan.from_mapping({"width": 8, "retrieved": 8, "proposals": 16,
    ...     "screen_rollouts": 2, "keep": 4, "rollouts": 8, "incumbent": False,
    ...     "challenge": "median", "seed": 1000000})
    >>> plan.describe()
    '16 proposals (8 model beams, 8 library gaits) x 2 rollouts, the 4 best x 8 more: 64 rollouts'
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields

import torch
from torch import Tensor

from ._checks import is_int
from .baselines import nearest_examples
from .seeds import SeedPlan
from .verify import SCREEN_KEYS, check_screen_budget, screen, verify

__all__ = ["Proposal", "ProposalPlan", "judge", "propose"]

#: how a challenger replaces the incumbent (:attr:`ProposalPlan.challenge`)
CHALLENGES = ("median", "paired")


@dataclass(frozen=True)
class ProposalPlan:
    """The proposals of one inference and the rollouts that judge them.

    Attributes:
        width: the model's beams (the paper: 8).
        retrieved: the library's nearest gaits, after the beams (the paper: 0).
        proposals: all of them: the beams, the library gaits, then draws from the model's
            per-parameter distributions for the rest. More than ``width`` screens them.
        screen_rollouts: screening: the first round's rollouts of every proposal ...
        keep: ... and how many of them go on to ``rollouts`` more.
        rollouts: rollouts per proposal (unscreened) or per finalist (screened).
        incumbent: the nearest library gait is a finalist whatever its screening, and the
            finalists are compared on the second round's rollouts alone (needs
            ``retrieved``).
        challenge: with an incumbent, how a finalist replaces it: ``median`` (a higher
            median over the second round) or ``paired`` (that, and its paired differences
            on the same seeds positive by a one-sided Wilcoxon test at 0.05).
        seed: the :class:`~dcgait.seeds.SeedPlan` base of the rollout seeds.
    """

    width: int
    retrieved: int
    proposals: int
    screen_rollouts: int
    keep: int
    rollouts: int
    incumbent: bool
    challenge: str
    seed: int

    @classmethod
    def from_mapping(cls, cfg: Mapping, where: str = "search") -> ProposalPlan:
        """Validated plan from a config's ``search`` group; ``ValueError`` naming the key."""
        names = [f.name for f in fields(cls)]
        missing = [n for n in names if n not in cfg]
        if missing or set(cfg) - set(names):
            raise ValueError(f"{where}: expected keys {', '.join(names)}, got "
                             f"{', '.join(sorted(cfg))}")
        if not isinstance(cfg["incumbent"], bool):
            raise ValueError(f"{where}.incumbent={cfg['incumbent']!r}: need true or false")
        if cfg["challenge"] not in CHALLENGES:
            raise ValueError(f"{where}.challenge={cfg['challenge']!r}: need one of "
                             f"{', '.join(CHALLENGES)}")
        for name in (n for n in names if n not in ("incumbent", "challenge")):
            value, least = cfg[name], 0 if name in ("retrieved", "seed") else 1
            if not is_int(value) or value < least:
                raise ValueError(f"{where}.{name}={value!r}: need an integer >= {least}")
        plan = cls(**{n: cfg[n] if n in ("incumbent", "challenge") else int(cfg[n])
                      for n in names})
        if plan.proposals < plan.width + plan.retrieved:
            raise ValueError(f"{where}.proposals={plan.proposals} is less than {where}.width="
                             f"{plan.width} + {where}.retrieved={plan.retrieved}: the "
                             f"proposals are the beams, the library gaits, then draws")
        if plan.screened:
            check_screen_budget({k: cfg[k] for k in SCREEN_KEYS}, where)
        if plan.incumbent and not plan.retrieved:
            raise ValueError(f"{where}.incumbent=true needs {where}.retrieved >= 1: the "
                             f"incumbent is the nearest library gait")
        if plan.incumbent and plan.keep < 2:
            raise ValueError(f"{where}.keep={plan.keep}: with {where}.incumbent=true keep >= 2 "
                             f"(the incumbent and a challenger)")
        return plan

    @property
    def draws(self) -> int:
        """Proposals drawn from the model's distributions."""
        return self.proposals - self.width - self.retrieved

    @property
    def screened(self) -> bool:
        """Whether the proposals are judged in two rounds."""
        return self.proposals > self.width

    @property
    def total_rollouts(self) -> int:
        """Rollouts the plan spends, at most (fewer when the library holds fewer gaits)."""
        if self.screened:
            return self.proposals * self.screen_rollouts + self.keep * self.rollouts
        return self.proposals * self.rollouts

    def describe(self) -> str:
        """The plan in words, e.g. ``16 proposals (8 model beams, 8 library gaits) x 2
        rollouts, the 4 best x 8 more: 64 rollouts``."""
        parts = [f"{n} {what}" for n, what in ((self.width, "model beams"),
                                               (self.retrieved, "library gaits"),
                                               (self.draws, "model draws")) if n]
        if not self.screened:
            return (f"{self.proposals} model beams x {self.rollouts} rollouts: "
                    f"{self.total_rollouts} rollouts")
        others = "the best other" if self.keep == 2 else f"the {self.keep - 1} best others"
        second = (f"the nearest library gait and {others} x {self.rollouts} more, chosen on "
                  f"those" + (", another only by a paired test" if self.challenge == "paired"
                              else "")
                  if self.incumbent else f"the {self.keep} best x {self.rollouts} more")
        return (f"{self.proposals} proposals ({', '.join(parts)}) x {self.screen_rollouts} "
                f"rollouts, {second}: {self.total_rollouts} rollouts")


@dataclass(frozen=True)
class Proposal:
    """One candidate gait and where it came from.

    Attributes:
        source: ``"beam"``, ``"library"`` or ``"draw"``.
        label: for people, e.g. ``model beam 0``, ``library gait normal_h0.000_s0``.
        params: ``48`` float64 CPG parameters.
        levels: ``48`` grid levels (the model's proposals), else None.
        log_likelihood: the model's log-likelihood of ``levels`` (its proposals), else None.
        provenance: JSON-able: the beam's or draw's index, or the library example's id,
            context, library reward, GA seed and git revision, and its rank in retrieval.
    """

    source: str
    label: str
    params: Tensor
    levels: Tensor | None
    log_likelihood: float | None
    provenance: dict


def propose(model, library, robot, obstacle_height: float, behavior: str,
            plan: ProposalPlan) -> list[Proposal]:
    """The plan's proposals for one context: beams, library gaits, draws, in that order.

    Args:
        model: the :class:`~dcgait.factor_graph.FactorGraph` (its features and levels).
        library: the :class:`~dcgait.library.BehaviorLibrary` retrieval proposes from.
        robot: the :class:`~dcgait.robot.Morphology` (with its faults).
        obstacle_height: metres.

    Returns:
        ``width + min(retrieved, len(library)) + draws`` proposals.
    """
    near = nearest_examples(library, model.spec, robot, obstacle_height, plan.retrieved,
                            behavior)
    retrieved = [Proposal("library", f"library gait {ex.id}", ex.params_tensor(), None, None,
                          {"id": ex.id, "robot": ex.morphology.name,
                           "obstacle_height": ex.obstacle_height, "library_reward": ex.reward,
                           "ga_seed": ex.seed, "git_revision": ex.provenance.get("git_revision"),
                           "retrieval_rank": rank})
                 for rank, ex in enumerate(near)]
    ours = _model_proposals(model, robot, obstacle_height, behavior, plan,
                            [p.params for p in retrieved])
    return [*ours[:plan.width], *retrieved, *ours[plan.width:]]


def _model_proposals(model, robot, obstacle_height: float, behavior: str, plan: ProposalPlan,
                     retrieved: list[Tensor]) -> list[Proposal]:
    """The model's ``width`` best beams that are neither among the ``retrieved`` gaits nor
    repeat an earlier beam, then its draws. A model whose beams are whole library gaits
    (:class:`~dcgait.gait_modes.GaitModes`) would otherwise propose the nearest ones twice;
    it is asked for more beams instead, until it has no more."""
    fetch = plan.width
    while True:
        levels, params, loglik = model.candidates(robot, obstacle_height, behavior, fetch,
                                                  fetch + plan.draws,
                                                  torch.Generator().manual_seed(plan.seed))
        fetched = min(fetch, len(levels) - plan.draws)
        beams, seen = [], list(retrieved)
        for i in range(fetched):
            if not any(torch.equal(params[i], gait) for gait in seen):
                beams.append(i)
                seen.append(params[i])
        if len(beams) >= plan.width or fetched < fetch:
            break
        fetch *= 2
    origin = getattr(model, "origin", None)
    ours = []
    for rank, i in enumerate(beams[:plan.width]):
        found = origin(levels[i], params[i]) if origin else {}
        what = (f" ({'library gait' if found['exact'] else 'a variant of'} {found['mode']})"
                if found else "")
        ours.append(Proposal("beam", f"model beam {rank}{what}", params[i], levels[i],
                             float(loglik[i]), {"beam": rank, **found}))
    ours += [Proposal("draw", f"model draw {d}", params[i], levels[i], float(loglik[i]),
                      {"draw": d}) for d, i in enumerate(range(fetched, fetched + plan.draws))
             if i < len(levels)]
    return ours


def judge(proposals: list[Proposal], robot, terrain, evaluator, plan: ProposalPlan):
    """Roll the proposals out as the plan says and keep the best median (with an incumbent,
    the best median over the second round, the incumbent among equals).

    Returns:
        ``(results, chosen)``: per proposal its :class:`~dcgait.sim.RolloutResult` list
        (screening first, then any confirmation) and the kept proposal's index.
    """
    seeds = SeedPlan(plan.seed)
    params = torch.stack([p.params for p in proposals])
    if plan.screened:
        sources = [p.source for p in proposals]
        incumbent = sources.index("library") if plan.incumbent else None
        return screen(params, robot, terrain, evaluator, seeds.screen(plan.screen_rollouts),
                      seeds.protocol(plan.rollouts), min(plan.keep, len(proposals)), incumbent,
                      paired=plan.challenge == "paired")
    return verify(params, robot, terrain, evaluator, seeds.protocol(plan.rollouts))
