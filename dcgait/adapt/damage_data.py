"""Offline rollouts of a map's gaits on damaged robots: what each gait earns with a leg gone,
measured in simulation, for a set of damage conditions (the data of
:class:`dcgait.adapt.DamagePrior`).

A map says how its gaits walk on the intact robot; these rollouts say how the same gaits
walk after each damage of a set. A prior learned from them predicts, for a damage it was
not shown, which gaits keep walking: those that survived the other damages, and those that
never leaned on the legs now lost. On disk it is a compressed ``.npz`` with the arrays of
:class:`DamageRollouts` and its provenance as JSON text.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
from torch import Tensor

from .._io import atomic_write
from ..robot import LEG_NAMES
from .maps import GaitMap, map_from_gaits

__all__ = ["DamageRollouts", "choose_gaits", "load_damage_rollouts", "measure_damage",
           "mirror_condition"]


def mirror_condition(condition: str) -> str:
    """The left-right mirror image of a condition's name (``LF_RB_missing`` ->
    ``RF_LB_missing``, leg order as written): the same damage on the robot's other side."""
    swap = {"L": "R", "R": "L"}
    return "_".join(part[0].translate(str.maketrans(swap)) + part[1:]
                    if part[:2] in LEG_NAMES else part for part in condition.split("_"))


@dataclass(frozen=True)
class DamageRollouts:
    """A map's gaits rolled out on damaged robots.

    Attributes:
        preset: the intact robot's preset.
        conditions: ``K`` condition names (e.g. ``LF_missing``), in the damage set's order.
        missing: ``K x 6`` whether each leg (LF..RB) is missing under each condition.
        gaits: ``N`` indices into the map of the gaits rolled out.
        params: ``N x 48`` those gaits (a check that the map is the one measured).
        rewards: ``K x N`` median reward over the rollouts (eq. 4).
        descriptors: ``K x N x 6`` mean duty factors on the damaged robot.
        provenance: config, seeds, git revision, the map's digest.
    """

    preset: str
    conditions: tuple[str, ...]
    missing: Tensor
    gaits: Tensor
    params: Tensor
    rewards: Tensor
    descriptors: Tensor
    provenance: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        k, n = len(self.conditions), self.gaits.shape[0]
        shapes = {"missing": (k, 6), "params": (n, 48), "rewards": (k, n),
                  "descriptors": (k, n, 6)}
        for name, shape in shapes.items():
            if tuple(getattr(self, name).shape) != shape:
                raise ValueError(f"damage rollouts: {name} must be {shape}, got "
                                 f"{tuple(getattr(self, name).shape)}")
        if not bool(torch.isfinite(self.rewards).all()):
            raise ValueError("damage rollouts: rewards must be finite")

    def check_map(self, gait_map: GaitMap) -> None:
        """Raise a one-line error unless these rollouts are of ``gait_map``'s gaits."""
        if int(self.gaits.max()) >= len(gait_map) or not torch.allclose(
                gait_map.params[self.gaits].to(self.params), self.params):
            raise ValueError(f"damage rollouts of {self.preset}: measured on another map "
                             f"than the one given ({len(gait_map)} elites); rebuild them with "
                             f"dcgait damage-rollouts")

    def save(self, path: Path | str) -> Path:
        """Write as a compressed ``.npz`` (atomically)."""
        arrays = {"preset": np.array(self.preset), "conditions": np.array(self.conditions),
                  "missing": self.missing.numpy(), "gaits": self.gaits.numpy(),
                  "params": self.params.numpy(), "rewards": self.rewards.numpy(),
                  "descriptors": self.descriptors.numpy(),
                  "provenance": np.array(json.dumps(self.provenance))}
        return atomic_write(path, lambda f: np.savez_compressed(f, **arrays))


def load_damage_rollouts(path: Path | str) -> DamageRollouts:
    """Read a :class:`DamageRollouts` file; one-line errors naming it."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"damage rollouts {path}: no such file; dcgait damage-rollouts "
                                f"builds it")
    try:
        with np.load(path, allow_pickle=False) as data:
            return DamageRollouts(
                str(data["preset"]), tuple(str(c) for c in data["conditions"]),
                torch.as_tensor(data["missing"], dtype=torch.bool),
                torch.as_tensor(data["gaits"], dtype=torch.int64),
                torch.as_tensor(data["params"], dtype=torch.float64),
                torch.as_tensor(data["rewards"], dtype=torch.float64),
                torch.as_tensor(data["descriptors"], dtype=torch.float64),
                json.loads(str(data["provenance"])))
    except (KeyError, ValueError, OSError) as e:
        raise ValueError(f"damage rollouts {path}: not readable ({type(e).__name__}: {e}); "
                         f"rebuild it with dcgait damage-rollouts") from None


def choose_gaits(gait_map: GaitMap, best: int, per_leg: int) -> Tensor:
    """The map gaits worth rolling out on damaged robots, sorted indices: the ``best`` by
    simulated reward and, for each leg, the ``per_leg`` with the lowest duty factor on it
    among the better half (gaits that can walk without that leg, if any can)."""
    order = torch.argsort(gait_map.rewards, descending=True)
    chosen = set(order[:best].tolist())
    better = order[:max(len(order) // 2, 1)]
    for leg in range(6):
        light = better[torch.argsort(gait_map.descriptors[better, leg], stable=True)]
        chosen.update(light[:per_leg].tolist())
    return torch.tensor(sorted(chosen), dtype=torch.int64)


def measure_damage(evaluator, gait_map: GaitMap, robots: list[tuple[str, object]], terrain,
                   gaits: Tensor, seeds, out: Path | str | None = None,
                   provenance: dict | None = None, log=print) -> DamageRollouts:
    """Roll out ``gait_map``'s ``gaits`` on each damaged robot.

    Resumable: after each condition the rollouts so far are written to ``out``; a file there
    from the same gaits and seeds is continued, one from others refused.

    Args:
        evaluator: a :class:`dcgait.evaluators.Evaluator`.
        robots: ``(condition, Morphology)`` pairs, the damaged robots.
        gaits: ``N`` map indices (:func:`choose_gaits`).
        seeds: ``seeds(k)`` -> the rollout seeds of condition ``k`` (the same for every gait).
    """
    provenance = dict(provenance or {})
    provenance["seeds"] = [list(seeds(k)) for k in range(len(robots))]
    done: dict[str, tuple[Tensor, Tensor]] = {}
    if out is not None and Path(out).is_file():
        old = load_damage_rollouts(out)
        if not torch.equal(old.gaits, gaits) or any(
                old.provenance.get("seeds", [])[i] != provenance["seeds"][i]
                for i in range(min(len(robots), len(old.provenance.get("seeds", []))))):
            raise ValueError(f"damage rollouts {out}: written for other gaits or seeds; use "
                             f"another path or delete it")
        done = {c: (old.rewards[i], old.descriptors[i]) for i, c in enumerate(old.conditions)}
    params = gait_map.params[gaits].to(torch.float64)
    result = None
    for k, (condition, robot) in enumerate(robots):
        if condition not in done:
            measured = map_from_gaits(evaluator, robot, terrain, params, list(seeds(k)))
            done[condition] = (measured.rewards, measured.descriptors)
            log(f"{condition}: {len(gaits)} gaits x {len(seeds(k))} rollouts, best median "
                f"{float(measured.rewards.max()):.3f}")
        names = [c for c, _ in robots[:k + 1]]
        result = DamageRollouts(
            robots[0][1].intact.name, tuple(names),
            torch.tensor([list(r.missing_legs) for _, r in robots[:k + 1]], dtype=torch.bool),
            gaits, params, torch.stack([done[c][0] for c in names]),
            torch.stack([done[c][1] for c in names]), provenance)
        if out is not None:
            result.save(out)
    if result is None:
        raise ValueError("damage rollouts: no damaged robot given")
    return result
