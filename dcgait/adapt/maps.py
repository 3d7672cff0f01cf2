"""A map of gaits for the IT&E prior: parameters, duty factors and simulated rewards.

The prior needs only the triple (``params N x 48``, ``descriptors N x 6``, ``rewards N``),
whatever built it: a MAP-Elites repertoire's elites, or any gaits rolled out on the intact
robot (:func:`map_from_gaits`). On disk it is a JSON object, a ``torch.save`` dict or a
``.npz`` archive (a repertoire file is one) with those three keys (and optionally
``labels`` and ``provenance``; other keys are ignored).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
from torch import Tensor

from .._io import atomic_write_text
from ..cpg import validate_params

__all__ = ["GaitMap", "load_map", "map_from_gaits", "save_map"]


@dataclass(frozen=True)
class GaitMap:
    """Gaits with their behavior and reward on the intact robot.

    Attributes:
        params: ``N x 48``.
        descriptors: ``N x 6`` duty factors (legs LF..RB).
        rewards: ``N`` simulated rewards (eq. 4).
        labels: ``N`` names (default ``map 0``, ``map 1``...).
        provenance: who built it and how.
    """

    params: Tensor
    descriptors: Tensor
    rewards: Tensor
    labels: tuple[str, ...] = ()
    provenance: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        n = self.params.shape[0] if self.params.dim() == 2 else -1
        if n < 1 or self.params.shape[1] != 48:
            raise ValueError(f"map: params must be N x 48, got {tuple(self.params.shape)}")
        validate_params(self.params)
        if self.descriptors.shape != (n, 6) or self.rewards.shape != (n,):
            raise ValueError(f"map: expected descriptors {n} x 6 and rewards {n}, got "
                             f"{tuple(self.descriptors.shape)} and {tuple(self.rewards.shape)}")
        if not self.labels:
            object.__setattr__(self, "labels", tuple(f"map {i}" for i in range(n)))
        if len(self.labels) != n:
            raise ValueError(f"map: {len(self.labels)} labels for {n} gaits")

    def __len__(self) -> int:
        return self.params.shape[0]


def save_map(gait_map: GaitMap, path: Path | str) -> Path:
    """Write ``gait_map`` as JSON (atomically)."""
    path = Path(path)
    atomic_write_text(path, json.dumps({
        "params": gait_map.params.tolist(), "descriptors": gait_map.descriptors.tolist(),
        "rewards": gait_map.rewards.tolist(), "labels": list(gait_map.labels),
        "provenance": gait_map.provenance}) + "\n")
    return path


def load_map(path: Path | str) -> GaitMap:
    """Read a map (``.json``, ``.npz`` or a ``torch.save`` dict); one-line errors naming the
    file."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"map {path}: no such file")
    try:
        if path.suffix == ".json":
            doc = json.loads(path.read_text())
        elif path.suffix == ".npz":
            with np.load(path, allow_pickle=False) as data:
                doc = {key: data[key] for key in ("params", "descriptors", "rewards")
                       if key in data.files}
        else:
            doc = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # any unreadable file is one user error
        raise ValueError(f"map {path}: not readable ({type(e).__name__}: {e})") from None
    missing = {"params", "descriptors", "rewards"} - set(doc if isinstance(doc, dict) else {})
    if missing:
        raise ValueError(f"map {path}: missing {sorted(missing)} (need params, descriptors, "
                         f"rewards)")
    try:
        return GaitMap(*(torch.as_tensor(doc[k], dtype=torch.float64)
                         for k in ("params", "descriptors", "rewards")),
                       tuple(doc.get("labels") or ()), dict(doc.get("provenance") or {}))
    except ValueError as e:
        raise ValueError(f"map {path}: {e}") from None


def map_from_gaits(evaluator, robot, terrain, params: Tensor, seeds: list[int],
                   labels: list[str] | None = None, provenance: dict | None = None) -> GaitMap:
    """Measure a map: every gait rolled out on ``robot`` (the intact one) under ``seeds``,
    its reward the median and its descriptor the mean duty factors over them.

    Args:
        evaluator: a :class:`dcgait.evaluators.Evaluator`.
        params: ``N x 48``.
        seeds: ``S`` rollout seeds, the same for every gait.
    """
    n, s = params.shape[0], len(seeds)
    rewards, duty = evaluator.evaluate_descriptors(robot, terrain,
                                                   params.repeat_interleave(s, dim=0),
                                                   list(seeds) * n)
    return GaitMap(params.to(torch.float64), duty.reshape(n, s, 6).mean(1),
                   rewards.reshape(n, s).median(1).values, tuple(labels or ()),
                   dict(provenance or {}))
