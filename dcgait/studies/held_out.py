"""Contexts the model never saw: leave one context out, its variants and their tests.

The validation contexts choose which variant of the model is *the* model, the test contexts
judge it (:func:`held_out_tests`, Holm within each split); two families, choosing among 8
candidates on the protocol's rollouts and the first candidate alone (one query, no
rollouts).
"""

from __future__ import annotations

import torch

from .stats import paired_tests

#: the model's variants in :meth:`~dcgait.studies.paper.PaperStudy.leave_one_context_out`,
#: each choosing among several candidates
HELD_OUT_VARIANTS = ("graphical_model", "graphical_model_modes", "graphical_model_gaits",
                     "graphical_model_refined")
#: their and the library's one-candidate forms (what a robot gets from one query, no rollouts)
HELD_OUT_FIRST = {m: m + "_first" for m in (*HELD_OUT_VARIANTS, "retrieval", "context_free")}


#: per proposer family of the leave-one-context-out study: the model's variants, the rivals
HELD_OUT_FAMILIES = {
    "choosing among 8": (HELD_OUT_VARIANTS, ("retrieval", "context_free", "random", "ga")),
    "one query, no rollouts": (tuple(HELD_OUT_FIRST[m] for m in HELD_OUT_VARIANTS),
                               ("retrieval_first", "context_free_first", "ga")),
}


def held_out_tests(rows: list[dict]) -> list[dict]:
    """Every model variant against its family's rivals, Holm across the cells of each split
    (validation, test) separately; each test dict gets its ``split``."""
    tests = []
    for split in ("validation", "test"):
        mine = [r for r in rows if r["split"] == split]
        for variants, rivals in HELD_OUT_FAMILIES.values():
            for variant in variants:
                tests += [t | {"split": split} for t in paired_tests(mine, variant, rivals)]
    return tests


def level_spread(levels: torch.Tensor) -> float | None:
    """How different a method's candidates are: the mean, over pairs of the ``n x 48``
    candidates, of the number of parameters on different levels (None for one candidate)."""
    n = levels.shape[0]
    if n < 2:
        return None
    differ = (levels.unsqueeze(0) != levels.unsqueeze(1)).sum(-1).double()
    return float(differ.sum() / (n * (n - 1)))
