"""The labelled correspondences of a behavior library: what the factor graph is trained on.

Each example's context features and its 48 parameters' levels become the rows of a
classification per (parameter, level) (:class:`LabelledSet`), the correspondences of h2sl;
:mod:`dcgait.training` fits the factor graph to them.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import torch
from torch import Tensor

from .cpg import NUM_PARAMS
from .features import Discretization, FeatureSpec
from .library import BehaviorLibrary, Example

__all__ = ["LabelledSet"]


@dataclass
class LabelledSet:
    """Labelled correspondences of a behavior library, stored compactly.

    Each example yields ``48 x levels`` rows ``(context, parameter, level, label)``, label 1
    (true) at the parameter's nearest level and 0 elsewhere. Contexts are stored once
    (``E x C``). Examples with the same context *and* the same levels are merged into one
    with ``weight`` = their count, so the training objective equals that of the unmerged data
    (h2sl drops such duplicates instead, which would let the library's sampling of contexts
    decide nothing). Rows are sorted by context.

    Attributes:
        spec: the features the contexts were encoded with.
        contexts: ``E x C`` unique context feature vectors (float64, 0/1).
        example_context: ``G`` long, the context of each merged example.
        example_levels: ``G x 48`` long, its true levels.
        example_weight: ``G`` float64, how many library examples it stands for (the sum of
            their weights).
        example_ids: ``G`` tuples of the library ids merged into each.
        context, parameter, level, label: ``R`` long, ``R = G * 48 * levels``.
        weight: ``R`` float64, the row's example weight.
    """

    spec: FeatureSpec
    contexts: Tensor
    example_context: Tensor
    example_levels: Tensor
    example_weight: Tensor
    example_ids: list[tuple[str, ...]]
    context: Tensor
    parameter: Tensor
    level: Tensor
    label: Tensor
    weight: Tensor

    def __len__(self) -> int:
        return self.context.numel()

    @classmethod
    def from_library(cls, library: BehaviorLibrary | Iterable[Example], spec: FeatureSpec,
                     discretization: Discretization,
                     weights: Iterable[float] | None = None) -> LabelledSet:
        """Discretize and label every example.

        Args:
            weights: one positive weight per example (default 1): how much its rows count
                in the objective, e.g. more for gaits found with a larger GA budget.

        Raises:
            ValueError: no examples, a discretization whose level count differs from the
                spec's, or an example outside the spec's domain.
        """
        examples = list(library.examples if isinstance(library, BehaviorLibrary) else library)
        if not examples:
            raise ValueError("labelled set: the library has no examples")
        if discretization.levels != spec.levels:
            raise ValueError(f"labelled set: discretization has {discretization.levels} levels "
                             f"but the feature spec expects {spec.levels}")
        weights = [1.0] * len(examples) if weights is None else [float(w) for w in weights]
        if len(weights) != len(examples) or not all(math.isfinite(w) and w > 0
                                                    for w in weights):
            raise ValueError(f"labelled set: expected {len(examples)} positive example "
                             f"weights, got {weights!r:.80}")
        contexts: dict[tuple, int] = {}
        merged: dict[tuple, list[str]] = {}
        mass: dict[tuple, float] = {}
        for ex, w in zip(examples, weights):
            try:
                x = spec.example_context(ex)
            except ValueError as e:
                raise ValueError(f"labelled set: example {ex.id}: {e}") from None
            c = contexts.setdefault(tuple(x.tolist()), len(contexts))
            levels = tuple(discretization.to_levels(ex.params_tensor()).tolist())
            merged.setdefault((c, levels), []).append(ex.id)
            mass[(c, levels)] = mass.get((c, levels), 0.0) + w
        # Sorting by context keeps each context's rows contiguous for minibatching.
        keys = sorted(merged, key=lambda k: k[0])
        example_context = torch.tensor([c for c, _ in keys])
        example_levels = torch.tensor([lv for _, lv in keys])
        example_weight = torch.tensor([mass[k] for k in keys], dtype=torch.float64)
        g, p, l = torch.meshgrid(torch.arange(len(keys)), torch.arange(NUM_PARAMS),
                                 torch.arange(spec.levels), indexing="ij")
        g, p, l = g.flatten(), p.flatten(), l.flatten()
        return cls(
            spec=spec,
            contexts=torch.tensor(list(contexts), dtype=torch.float64),
            example_context=example_context,
            example_levels=example_levels,
            example_weight=example_weight,
            example_ids=[tuple(merged[k]) for k in keys],
            context=example_context[g],
            parameter=p,
            level=l,
            label=(example_levels[g, p] == l).long(),
            weight=example_weight[g],
        )
