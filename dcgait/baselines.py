"""What the factor graph is judged against: the rivals in its own terms, and held-out contexts.

The rivals: **retrieval** answers the library gaits of the contexts nearest the query, by the
number of the model's boolean context features on which they differ (:func:`retrieve`); the
**context-free** model answers each parameter's level frequencies in the library, whatever
the context (:func:`marginal_table`). The held-out contexts: the library's contexts in a
seeded validation and test half (:func:`split_contexts`), and leave-one-out training and
scoring against both rivals (:func:`leave_one_out`).
"""

from __future__ import annotations

import json
from collections.abc import Mapping

import torch
from torch import Tensor

from .factor_graph import FactorGraph
from .features import Discretization, FeatureSpec
from .library import BehaviorLibrary, Example
from .robot import Morphology
from .training import LabelledSet, TrainConfig, nearest_level_accuracy, train

__all__ = ["context_key", "leave_one_out", "marginal_table", "nearest_examples", "retrieve",
           "split_contexts"]


def retrieve(library: BehaviorLibrary, spec: FeatureSpec, robot: Morphology, height: float,
             n: int, behavior: str = "walk") -> torch.Tensor:
    """Nearest-neighbour retrieval: the library gaits of the contexts nearest to the query,
    ``n x 48`` (fewer if the library is smaller), nearest first (:func:`nearest_examples`)."""
    return torch.stack([ex.params_tensor()
                        for ex in nearest_examples(library, spec, robot, height, n, behavior)])


def nearest_examples(library: BehaviorLibrary, spec: FeatureSpec, robot: Morphology,
                     height: float, n: int, behavior: str = "walk") -> list[Example]:
    """The ``n`` library examples of the contexts nearest to the query (fewer if the library
    is smaller), nearest first.

    The distance is the model's own: the number of the spec's boolean context features
    (behavior, height thresholds, leg-geometry thresholds, damage) on which the two contexts
    differ; ties go to the nearer obstacle height, then to the better-rewarded gait.
    """
    query = spec.context_features(robot, height, behavior)
    return sorted(library, key=lambda ex: (
        int((spec.context_features(ex.morphology, ex.obstacle_height, ex.behavior) != query)
            .sum()), abs(ex.obstacle_height - height), -ex.reward))[:n]


def marginal_table(library: BehaviorLibrary | list[Example],
                   discretization: Discretization) -> Tensor:
    """The context-free model: each parameter's level frequencies in the library (add-one
    smoothed), as a ``48 x L`` log-probability table for :func:`dcgait.search.beam_search`;
    its argmax (ties: the lowest level) is every parameter's most common level."""
    levels = discretization.to_levels(torch.stack([ex.params_tensor() for ex in library]))
    counts = torch.stack([torch.bincount(levels[:, j], minlength=discretization.levels)
                          for j in range(levels.shape[1])]).double() + 1.0
    return (counts / counts.sum(dim=1, keepdim=True)).log()


def context_key(example: Example) -> tuple:
    """What the model sees of an example: behavior, robot (lengths and faults) and height."""
    robot = {k: v for k, v in example.morphology.to_dict().items() if k != "name"}
    return example.behavior, json.dumps(robot, sort_keys=True), round(example.obstacle_height, 9)


def split_contexts(library: BehaviorLibrary | list[Example], seed: int = 0,
                   ) -> tuple[list[tuple], list[tuple]]:
    """The library's contexts (:func:`context_key`) in two seeded halves: *validation*
    contexts, on which every design is chosen (the regularization, the proposer), and *test*
    contexts, looked at once with the chosen design. Validation gets the larger half; each
    half keeps library order."""
    keys = list(dict.fromkeys(context_key(e) for e in library))
    order = torch.randperm(len(keys), generator=torch.Generator().manual_seed(seed)).tolist()
    chosen = set(order[:(len(keys) + 1) // 2])
    return ([k for i, k in enumerate(keys) if i in chosen],
            [k for i, k in enumerate(keys) if i not in chosen])


def leave_one_out(library: BehaviorLibrary | list[Example], spec: FeatureSpec,
                  discretization: Discretization, cfg: TrainConfig | Mapping | None = None,
                  seed: int = 0, by: str = "example", contexts: list[tuple] | None = None,
                  ) -> dict:
    """Hold out each example (or each context with all its examples), train on the rest and
    score the held-out gaits' nearest levels — beside the context-free predictor that
    answers every parameter's most common level among the training examples (ties: the
    lowest level), which a model must beat to have learned anything from the context, and
    retrieval, which answers the nearest training context's gait
    (:func:`retrieve`).

    Args:
        by: ``"example"`` (one GA run out at a time) or ``"context"`` (every example of
            the same behavior, robot and height out at once, :func:`context_key`).
        contexts: hold out only the examples of these contexts (e.g. one half of
            :func:`split_contexts`); the rest of the library always trains.

    Returns:
        ``accuracy``, ``context_free`` and ``retrieval`` (mean held-out nearest-level
        accuracies) and ``per_example`` (``{id: (model, context-free, retrieval)}``).
    """
    if by not in ("example", "context"):
        raise ValueError(f"leave_one_out: by={by!r}, choose 'example' or 'context'")
    examples = list(library.examples if isinstance(library, BehaviorLibrary) else library)
    key = (lambda e: e.id) if by == "example" else context_key
    groups = list(dict.fromkeys(key(e) for e in examples if contexts is None
                                or context_key(e) in contexts))
    if len(dict.fromkeys(key(e) for e in examples)) < 2:
        raise ValueError(f"leave_one_out: needs at least two {by}s")
    if not groups:
        raise ValueError("leave_one_out: none of the given contexts is in the library")
    per_example = {}
    for group in groups:
        held_out = [e for e in examples if key(e) == group]
        rest = [e for e in examples if key(e) != group]
        model, _ = train(FactorGraph(spec), LabelledSet.from_library(rest, spec, discretization),
                         cfg, seed=seed)
        common = marginal_table(rest, discretization).argmax(dim=1)
        first = held_out[0]
        nearest = discretization.to_levels(retrieve(rest, spec, first.morphology,
                                                    first.obstacle_height, 1, first.behavior)[0])
        for example in held_out:
            test = LabelledSet.from_library([example], spec, discretization)
            truth = discretization.to_levels(example.params_tensor())
            per_example[example.id] = (nearest_level_accuracy(model, test),
                                       float((truth == common).double().mean()),
                                       float((truth == nearest).double().mean()))
    n = len(per_example)
    return {"accuracy": sum(m for m, _, _ in per_example.values()) / n,
            "context_free": sum(c for _, c, _ in per_example.values()) / n,
            "retrieval": sum(r for _, _, r in per_example.values()) / n,
            "per_example": per_example}
