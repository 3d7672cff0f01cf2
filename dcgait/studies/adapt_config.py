"""The adaptation study's settings (``conf/adapt_study.yaml``): its arms, dcgait's designs
and the checks of :meth:`AdaptStudyConfig.from_dict`, each error one line naming its key."""

from __future__ import annotations

from dataclasses import dataclass, field, fields

from .._checks import is_count, is_number
from ..adapt.loop import RECOMMENDATIONS

__all__ = ["ARMS", "AdaptStudyConfig", "CLAIM_TRIALS", "DESIGN_OPTIONS", "DESIGN_OVERRIDES",
           "FRESH_SEEDS", "PAPER_BEAMS", "REFERENCE_SEEDS"]

#: ``nearest``: the nearest library context's gait, unchanged (a robot with no pre-damage
#: gait); ``paper``: the paper's protocol within the budget (the factor graph's first
#: :data:`PAPER_BEAMS` beams for the robot's context, each rolled out ``trials //
#: PAPER_BEAMS`` times in turn, the best median so far recommended). Each was appended last,
#: so no other arm's seeds move.
ARMS = ("dcgait", "ite", "retrieval", "random", "cma", "pre_damage", "nearest", "paper")
#: The paper's protocol: this many of the factor graph's beams, each rolled out in turn.
PAPER_BEAMS = 8
#: ``learned_library``: the learned reward model over the map's gaits and retrieval's (the
#: nearest library contexts' gaits), on their normalized parameters.
PRIORS = ("learned", "damage", "ite", "retrieval", "learned_library")
#: Seed offsets from the study's base seed (trials: base + 100,000 cell + 10,000 arm +
#: 1,000 run + j, so cells, arms and runs never share a seed).
REFERENCE_SEEDS, FRESH_SEEDS = 8_000_000, 9_000_000
#: The BO settings a design may set for itself (else the study's).
DESIGN_OVERRIDES = ("noise_sd", "kappa", "local_weight")
#: What else a design may set: ``unload``, the weight of :class:`~dcgait.adapt.UnloadedPrior`
#: over a map prior where legs are missing (default 0: none); ``first``, the first trial
#: (``prior``: the prior's pick, default; ``pre_damage``: the gait the robot starts from,
#: :meth:`~dcgait.studies.adapt.AdaptStudy.start_gait`, the prior's pick recommended before
#: any trial; ``start``: that gait, which is also the recommendation before any trial).
#: ``recommend``: :class:`~dcgait.adapt.Adaptation`'s rule (``mean`` or ``lcb``); ``hold``
#: (only where a design sets it, so that no earlier design's records change): its ``hold``.
#: ``stride``: the prior's gaits with their stride scaled (:class:`~dcgait.adapt.StridePrior`;
#: 1: as built).
DESIGN_OPTIONS = {"unload": 0.0, "first": "prior", "recommend": "mean", "stride": 1.0}
FIRSTS = ("prior", "pre_damage", "start")
#: The trial counts the across-cells claims are made at.
CLAIM_TRIALS = (4, 8, 16)


@dataclass
class AdaptStudyConfig:
    """What the study runs (``conf/adapt_study.yaml``); :meth:`from_dict` checks it.

    Attributes:
        damage_set: a set's name or file (:func:`dcgait.robot.damage_set`).
        robots: the presets whose conditions are cells, in order.
        conditions: only these conditions (empty: all).
        validation: the conditions whose cells choose dcgait's design (per robot).
        arms: the arms run, a subset of :data:`ARMS`.
        designs: dcgait's candidate designs, ``name -> {prior, rollouts}``; the first is
            taken when there are no validation cells, unless ``fixed_design`` names another.
        fixed_design: dcgait's design in a study without validation cells (one of
            ``designs``; null: the first), e.g. another study's choice.
        trials: the budget, rollouts on the damaged robot.
        checkpoints: the trial counts whose recommendation is judged (ascending, <= trials).
        runs: independent runs of each arm per cell.
        fresh_rollouts: rollouts judging each recommended gait.
        reference_rollouts: selection rollouts of each reference candidate.
        seed: the base seed.
        noise_sd, kappa, local_weight, refine, refine_sd: the BO's settings (dcgait and
            retrieval; IT&E keeps kappa and noise_sd, with no refinement).
        ite_stop_ratio: IT&E's stopping rule.
        retrieved: the nearest library contexts retrieval takes the gaits of.
        cma_sigma: CMA-ES's initial step in the unit cube.
    """

    damage_set: str = "field"
    robots: list = field(default_factory=lambda: ["normal"])
    conditions: list = field(default_factory=list)
    validation: list = field(default_factory=list)
    arms: list = field(default_factory=lambda: list(ARMS))
    designs: dict = field(default_factory=lambda: {"learned": {"prior": "learned",
                                                               "rollouts": 1}})
    fixed_design: str | None = None
    trials: int = 16
    checkpoints: list = field(default_factory=lambda: [1, 2, 4, 8, 16])
    runs: int = 2
    fresh_rollouts: int = 8
    reference_rollouts: int = 8
    seed: int = 91_000_000
    noise_sd: float = 0.3
    kappa: float = 0.05
    local_weight: float = 0.25
    refine: int = 256
    refine_sd: float = 0.05
    ite_stop_ratio: float = 0.9
    retrieved: int = 8
    cma_sigma: float = 0.2

    @classmethod
    def from_dict(cls, d: dict) -> AdaptStudyConfig:
        """Checked; a bad value raises one line naming its key."""
        known = {f.name for f in fields(cls)}
        extra = sorted(set(d) - known)
        if extra:
            raise ValueError(f"adapt_study.{extra[0]}: unknown key; known: {sorted(known)}")
        c = cls(**d)

        def need(key: str, ok: bool, what: str) -> None:
            if not ok:
                raise ValueError(f"adapt_study.{key}={getattr(c, key)!r}: {what}")

        for key, low in (("trials", 1), ("runs", 1), ("fresh_rollouts", 2),
                         ("reference_rollouts", 1), ("seed", 0), ("refine", 0),
                         ("retrieved", 1)):
            need(key, is_count(getattr(c, key), low), f"need an integer >= {low}")
        for key, positive in (("noise_sd", True), ("kappa", False), ("local_weight", False),
                              ("refine_sd", True), ("cma_sigma", True)):
            need(key, is_number(getattr(c, key), positive),
                 "need a finite number " + ("> 0" if positive else ">= 0"))
        need("ite_stop_ratio", is_number(c.ite_stop_ratio, True) and c.ite_stop_ratio <= 1,
             "need a number in (0, 1]")
        need("robots", isinstance(c.robots, list) and bool(c.robots), "need a list of presets")
        need("arms", isinstance(c.arms, list) and bool(c.arms) and set(c.arms) <= set(ARMS)
             and len(set(c.arms)) == len(c.arms), f"need distinct arms of {list(ARMS)}")
        need("checkpoints", isinstance(c.checkpoints, list) and bool(c.checkpoints)
             and all(is_count(t, 1) and t <= c.trials for t in c.checkpoints)
             and c.checkpoints == sorted(set(c.checkpoints)),
             f"need ascending distinct trial counts in 1..trials={c.trials}")
        need("designs", isinstance(c.designs, dict) and bool(c.designs) and all(
            isinstance(v, dict) and {"prior", "rollouts"} <= set(v) <= {
                "prior", "rollouts", *DESIGN_OVERRIDES, *DESIGN_OPTIONS, "hold"}
            and v["prior"] in PRIORS
            and is_count(v["rollouts"], 1) and all(is_number(v[k], k == "noise_sd") for k in v
                                                  if k in (*DESIGN_OVERRIDES, "unload", "hold"))
            and v.get("first", "prior") in FIRSTS
            and v.get("recommend", "mean") in RECOMMENDATIONS
            and is_number(v.get("stride", 1.0), True) and v.get("stride", 1.0) <= 1
            and (not v.get("unload") or v["prior"] in ("ite", "learned"))
            for v in c.designs.values()),
             f"need name -> {{prior: one of {list(PRIORS)}, rollouts: integer >= 1, and "
             f"optionally {', '.join(DESIGN_OVERRIDES)}, unload (>= 0; with prior ite or "
             f"learned, whose gaits have map duty factors), hold (>= 0), first (one of "
             f"{list(FIRSTS)}), recommend (one of {list(RECOMMENDATIONS)}) and stride (in "
             f"(0, 1])}}")
        need("fixed_design", c.fixed_design is None or c.fixed_design in c.designs,
             f"need null or one of designs {list(c.designs)}")
        need("conditions", isinstance(c.conditions, list), "need a list of condition names")
        need("validation", isinstance(c.validation, list), "need a list of condition names")
        return c
