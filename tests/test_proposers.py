"""Tests of dcgait.proposers: the registry of a study's methods."""

from __future__ import annotations

import doctest

import pytest
import torch

from dcgait import proposers
from dcgait.proposers import Cell, Proposers
from dcgait.studies import beyond, paper


def test_docstring_examples():
    assert doctest.testmod(proposers, raise_on_error=True).attempted > 0


def test_a_registry_keeps_order_labels_and_screening_and_names_unknown_methods():
    registry = Proposers("demo")
    registry.register("b", "second")(lambda study, cell, g: torch.ones(2, 48))
    registry.register("a", "first, screened", screened=True)(
        lambda study, cell, g: torch.zeros(1, 48) + cell.height)
    assert list(registry) == ["b", "a"] and registry.labels() == {"b": "second",
                                                                  "a": "first, screened"}
    assert registry["a"].screened and not registry["b"].screened and "a" in registry
    assert registry.propose("a", None, Cell(None, 0.5), None).unique().tolist() == [0.5]
    with pytest.raises(ValueError, match=r"method='c': the demo study knows b, a"):
        registry.propose("c", None, Cell(None, 0.0), None)
    with pytest.raises(ValueError, match="registered twice"):
        registry.register("a", "again")


def test_every_configured_method_of_both_studies_is_registered():
    every = paper.ExperimentConfig(screen={"proposals": 4, "screen_rollouts": 1, "keep": 2},
                                   baselines=True).methods()
    assert set(every) <= set(paper.PROPOSERS)
    assert {m for m in every if paper.PROPOSERS[m].screened} == set(paper.SCREENED_METHODS)
    config = beyond.BeyondConfig(screen={"proposals": 4, "screen_rollouts": 1, "keep": 2})
    for case in ("unseen", "damaged"):
        methods = config.methods(case)
        assert set(methods) <= set(beyond.PROPOSERS)
        assert {m for m in methods if beyond.PROPOSERS[m].screened} == set(
            beyond.ADAPT_METHODS[case])
