"""Tests of dcgait.studies.methods: the methods both studies compare, written once."""

from __future__ import annotations

from types import SimpleNamespace

import pytest
import torch

from dcgait.features import Discretization
from dcgait.library import BehaviorLibrary
from dcgait.proposers import Cell
from dcgait.registry import DATA
from dcgait.studies import beyond, methods, paper


@pytest.fixture(scope="module")
def library():
    return BehaviorLibrary.load(DATA / "library.json")


def test_both_studies_register_the_same_functions():
    for name in ("ga", "random", "retrieval", "context_free", "ga_snapped"):
        assert paper.PROPOSERS[name].propose is beyond.PROPOSERS[name].propose is getattr(
            methods, name)
    assert paper.PROPOSERS["random_screened"].propose is \
        beyond.PROPOSERS["adapt_random"].propose is methods.random_screened


def test_the_context_free_beams_start_at_every_parameters_most_common_level(library):
    grid = Discretization(21)
    beams = methods.context_free_beams(library, grid, width=4)
    levels = grid.to_levels(torch.stack([ex.params_tensor() for ex in library]))
    mode = torch.stack([torch.bincount(levels[:, j], minlength=21).argmax()
                        for j in range(levels.shape[1])])
    assert beams.shape == (4, 48) and beams.dtype == torch.float64
    assert torch.equal(grid.to_levels(beams[0]), mode)
    assert len({tuple(b.tolist()) for b in beams}) == 4  # four different gaits


def test_random_gaits_stay_in_the_studys_range_and_follow_its_seed():
    study = SimpleNamespace(config=SimpleNamespace(width=5, screen={"proposals": 7}),
                            random_low=torch.full((48,), -0.5),
                            random_high=torch.full((48,), 0.5))
    cell = Cell(None, 0.0)
    a = methods.random(study, cell, torch.Generator().manual_seed(3))
    assert a.shape == (5, 48) and bool(((a >= -0.5) & (a <= 0.5)).all())
    assert torch.equal(a, methods.random(study, cell, torch.Generator().manual_seed(3)))
    assert methods.random_screened(study, cell, torch.Generator().manual_seed(3)).shape == (7, 48)


@pytest.mark.parametrize("config,group", [(paper.ExperimentConfig(screen={}), "experiment"),
                                          (beyond.BeyondConfig(), "beyond")])
def test_a_screened_method_without_a_budget_names_the_studys_setting(config, group):
    with pytest.raises(ValueError, match=rf"\({group}\.screen: proposals, screen_rollouts"):
        methods.screen_budget(SimpleNamespace(config=config))
