"""The damage ceiling: how much of the intact robot's reward the repertoire still holds for a
damaged robot, found by rolling its gaits out on that robot rather than by adapting.

For each condition of a damage set (:func:`dcgait.robot.damage_set`) on one robot,
``candidates`` elites are rolled out ``screen_rollouts`` times on the damaged robot: those of
the highest build reward and, where legs are missing, an ``unloaded_share`` of them the elites
that lean least on those legs (the lowest mean duty factor of the missing legs: the gaits a
map of diverse behaviors holds for exactly this loss). The ``choose_from`` best by screened
median are re-rolled on ``choice_rollouts`` choice seeds, and the best by that median is the
condition's gait. It and the pre-damage gait (the intact robot's best) are then judged on the
same ``fresh_rollouts`` fresh seeds on the damaged robot (paired). The *recovered fraction*
of a gait is its fresh median on the damaged robot over the pre-damage gait's fresh median on
the intact robot.

This is what a few-trial adaptation over the same map can at best reach with that many
rollouts: it is a ceiling for :mod:`dcgait.studies.adapt`, not a rival in it. Every seed is
from :func:`dcgait.repertoire.fresh_seeds`, at offsets no build and no other judge uses.

Resumable: each condition's record is written atomically to the checkpoint as it completes.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from .._checks import is_count, is_number
from .._io import atomic_write_text
from ..repertoire import Repertoire, fresh_seeds
from ..robot import Morphology
from ..sim import Terrain
from .adapt import condition_kind
from .stats import effect

__all__ = ["CeilingConfig", "candidates", "ceiling_markdown", "damage_ceiling"]

#: offsets of :func:`dcgait.repertoire.fresh_seeds` (the intact judge uses 0-2,999)
SCREEN, CHOICE, JUDGE = 10_000, 20_000, 30_000
#: a gait "does not lean on" a missing leg when the leg's duty factor is below this
UNLOADED = 0.1


@dataclass(frozen=True)
class CeilingConfig:
    """How hard the ceiling looks (see the module's docstring)."""

    candidates: int = 200
    screen_rollouts: int = 2
    choose_from: int = 8
    choice_rollouts: int = 8
    fresh_rollouts: int = 12
    unloaded_share: float = 0.5

    def __post_init__(self) -> None:
        if not (is_number(self.unloaded_share) and self.unloaded_share <= 1):
            raise ValueError(f"damage.unloaded_share={self.unloaded_share!r}: expected a "
                             f"fraction in [0, 1]")
        for name, value in asdict(self).items():
            if name != "unloaded_share" and not is_count(value, 1):
                raise ValueError(f"damage.{name}={value!r}: expected an integer >= 1")
        if self.choose_from > self.candidates:
            raise ValueError(f"damage.choose_from={self.choose_from}: expected at most "
                             f"damage.candidates={self.candidates}")


def _medians(ev, robot: Morphology, world: Terrain, params: torch.Tensor, seeds: list[int]
             ) -> tuple[np.ndarray, np.ndarray]:
    """Per gait, rewards on ``seeds`` (``G x n``) and mean duty factors (``G x 6``)."""
    n = len(seeds)
    rewards, duty = ev.evaluate_descriptors(robot, world, params.repeat_interleave(n, 0),
                                            seeds * len(params))
    return rewards.numpy().reshape(-1, n), duty.numpy().reshape(-1, n, 6).mean(axis=1)


def _missing(robot: Morphology) -> list[int]:
    """Indices (legs LF, LM, LB, RF, RM, RB) of the robot's missing legs."""
    return [i for i, gone in enumerate(robot.missing_legs) if gone]


def candidates(rep: Repertoire, robot: Morphology, cfg: CeilingConfig) -> torch.Tensor:
    """The elites screened on ``robot``: by build reward, and by unloading its missing legs
    (an elite in both lists counts once, and the reward list fills what is left)."""
    n = min(cfg.candidates, len(rep))
    missing = _missing(robot)
    by_reward = rep.best(len(rep)).tolist()
    if not missing:
        return torch.tensor(by_reward[:n])
    load = rep.descriptors[:, missing].mean(dim=1).numpy()
    by_unloading = np.lexsort((-rep.rewards.numpy(), load)).tolist()
    chosen = list(dict.fromkeys(by_unloading[:int(round(n * cfg.unloaded_share))]))
    chosen += [i for i in by_reward if i not in set(chosen)][:n - len(chosen)]
    return torch.tensor(chosen)


def _condition(rep: Repertoire, pre_damage: torch.Tensor, robot: Morphology, world: Terrain,
               ev, cfg: CeilingConfig) -> dict:
    top = candidates(rep, robot, cfg)
    screened, _ = _medians(ev, robot, world, rep.params[top],
                           fresh_seeds(cfg.screen_rollouts, SCREEN))
    short = top[np.argsort(-np.median(screened, axis=1), kind="stable")[:cfg.choose_from]]
    chosen_on, _ = _medians(ev, robot, world, rep.params[short],
                            fresh_seeds(cfg.choice_rollouts, CHOICE))
    chosen = int(short[int(np.argmax(np.median(chosen_on, axis=1)))])
    seeds = fresh_seeds(cfg.fresh_rollouts, JUDGE)
    fresh, duty = _medians(ev, robot, world, torch.stack([rep.params[chosen], pre_damage]),
                           seeds)
    return {"candidates": len(top), "chosen": chosen,
            "build_reward": float(rep.rewards[chosen]),
            "choice_median": float(np.median(chosen_on, axis=1).max()),
            "fresh": fresh[0].tolist(), "pre_damage_fresh": fresh[1].tolist(),
            "duty_factors": duty[0].tolist(), "pre_damage_duty_factors": duty[1].tolist(),
            "seeds": seeds,
            "rollouts": len(top) * cfg.screen_rollouts + len(short) * cfg.choice_rollouts
            + 2 * len(seeds)}


def damage_ceiling(rep: Repertoire, pre_damage: torch.Tensor, intact_median: float,
                   conditions: list[tuple[str, Morphology]], ev, world: Terrain,
                   cfg: CeilingConfig, checkpoint: Path | None = None,
                   progress: bool = True) -> list[dict]:
    """The best repertoire gait for each damaged robot, beside the pre-damage gait.

    Args:
        rep: the intact robot's repertoire.
        pre_damage: ``48`` parameters, the intact robot's best gait.
        intact_median: its fresh median on the intact robot (the fractions' denominator).
        conditions: ``(name, damaged robot)`` from :func:`dcgait.robot.damage_set`.
        ev: an evaluator; world: the terrain the repertoire was built on.
        checkpoint: a JSON file of finished conditions, read and extended (resumable).

    Returns:
        one record per condition, in order: the chosen elite, its and the pre-damage gait's
        fresh rewards on the damaged robot (paired seeds), recovered fractions, and the
        paired effect (chosen - pre-damage).
    """
    if not intact_median > 0:
        raise ValueError(f"damage ceiling: the pre-damage gait's intact median "
                         f"{intact_median:.3f} is not positive, so no fraction of it is "
                         f"meaningful; judge a gait that walks")
    done = {}
    if checkpoint and Path(checkpoint).exists():
        try:
            done = json.loads(Path(checkpoint).read_text())
        except json.JSONDecodeError as e:
            raise ValueError(f"{checkpoint}: not a damage-ceiling checkpoint ({e.msg}); "
                             f"delete it to start again") from None
    key = {"config": asdict(cfg), "pre_damage": pre_damage.tolist(), "robot": rep.robot}
    if done.get("key", key) != key:
        raise ValueError(f"{checkpoint}: written for other settings or another pre-damage "
                         f"gait; delete it or point damage.checkpoint elsewhere")
    records = done.get("conditions", {})
    for name, robot in tqdm(conditions, desc=f"damage ceiling {rep.robot}", unit="condition",
                            disable=not progress):
        if name not in records:
            records[name] = _condition(rep, pre_damage, robot, world, ev, cfg)
            if checkpoint:
                atomic_write_text(Path(checkpoint), json.dumps(
                    {"key": key, "conditions": records}) + "\n")
    out = []
    for name, robot in conditions:
        r = dict(records[name])
        fresh, pre = np.array(r["fresh"]), np.array(r["pre_damage_fresh"])
        missing = _missing(robot)
        unloaded = (rep.descriptors[:, missing] < UNLOADED).all(dim=1) if missing else None
        r.update(condition=name, kind=condition_kind(robot), faults=list(map(str, robot.faults)),
                 fresh_median=float(np.median(fresh)), pre_damage_median=float(np.median(pre)),
                 recovered=float(np.median(fresh)) / intact_median,
                 pre_damage_recovered=float(np.median(pre)) / intact_median,
                 gain=effect(fresh - pre).to_dict(),
                 unloaded_elites=None if unloaded is None else int(unloaded.sum()),
                 best_unloaded_build_reward=None if unloaded is None or not unloaded.any()
                 else float(rep.rewards[unloaded].max()))
        out.append(r)
    return out


def ceiling_markdown(records: list[dict], intact_median: float, reference: str,
                     cfg: CeilingConfig, goal: float = 0.8) -> str:
    """The report section: a row per condition, medians per kind, and for every single-leg
    condition below ``goal`` what the repertoire held for it."""
    lines = ["## Damage ceiling: the best repertoire gait for the damaged robot", "",
             f"For each condition, {cfg.candidates} elites (by build reward and, where legs "
             f"are missing, {cfg.unloaded_share:.0%} by the least load on them) rolled out "
             f"{cfg.screen_rollouts}× on the damaged robot, the best "
             f"{cfg.choose_from} re-rolled on {cfg.choice_rollouts} choice seeds, the best of "
             f"them and the pre-damage gait ({reference}) judged on the same "
             f"{cfg.fresh_rollouts} fresh seeds on the damaged robot. Recovered fraction = "
             f"fresh median on the damaged robot / the pre-damage gait's fresh median on the "
             f"intact robot ({intact_median:.3f}).", "",
             "| condition | kind | pre-damage gait | best repertoire gait | elite | "
             "best - pre-damage [95 % CI] (MDE) | rollouts |",
             "|---|---|---|---|---|---|---|"]
    for r in records:
        g = r["gain"]
        lines.append(f"| {r['condition']} | {r['kind']} | {r['pre_damage_recovered']:.2f} | "
                     f"**{r['recovered']:.2f}** | {r['chosen']} | {g['mean']:+.3f} "
                     f"[{g['low']:+.3f}, {g['high']:+.3f}] ({g['mde']:.2f}) | "
                     f"{r['rollouts']} |")
    lines.append("")
    for kind in dict.fromkeys(r["kind"] for r in records):
        mine = [r for r in records if r["kind"] == kind]
        fr = [r["recovered"] for r in mine]
        lines.append(f"- {kind} ({len(mine)}): median recovered fraction "
                     f"{np.median(fr):.2f} (pre-damage gait "
                     f"{np.median([r['pre_damage_recovered'] for r in mine]):.2f}); "
                     f"{sum(f >= goal for f in fr)} of {len(mine)} at least {goal}")
    short = [r for r in records if r["kind"] == "single leg" and r["recovered"] < goal]
    if short:
        lines += ["", f"Single-leg conditions below {goal}, and what the repertoire holds for "
                  f"them (an elite that does not lean on the leg has its duty factor below "
                  f"{UNLOADED}):", ""]
        for r in short:
            held = (f"{r['unloaded_elites']} such elites, the best of build reward "
                    f"{r['best_unloaded_build_reward']:.3f}" if r["unloaded_elites"]
                    else "no such elite")
            lines.append(f"- {r['condition']}: {r['recovered']:.2f}; the repertoire has "
                         f"{held}.")
    return "\n".join(lines) + "\n"
