from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from dcgait.ga import random_params
from dcgait.studies.efficiency import rollouts_to_reach
from dcgait.studies.paper import BASELINES, METHODS
from dcgait.studies.stats import anova, summarize


def _rows(effect: float, seed: int = 0) -> list[dict]:
    """Synthetic rollouts: the graphical model is ``effect`` better, more so at height 0."""
    rng = np.random.default_rng(seed)
    rows = []
    for height in (0.0, 0.05):
        for method in METHODS:
            shift = effect * (method == "graphical_model") * (2.0 if height == 0 else 1.0)
            for s in range(8):
                rows.append({"method": method, "robot": "normal", "height": height,
                             "candidate": 0, "chosen": True, "seed": s, "x_dist": 0.0,
                             "y_dist": 0.0, "reward": float(rng.normal(shift, 0.05)),
                             "fell": False})
            rows.append({**rows[-1], "candidate": 1, "chosen": False, "reward": 99.0})
    return rows


def test_summary_uses_only_the_kept_candidate_and_brackets_the_median():
    summary = summarize(_rows(1.0), resamples=500)
    assert len(summary) == 2 * len(METHODS)
    for cell in summary:
        assert cell["n"] == 8 and cell["ci_low"] <= cell["median"] <= cell["ci_high"]
        assert cell["median"] < 50  # the unchosen candidate's 99 never enters


def test_anova_finds_a_real_effect_and_not_a_null_one():
    strong = anova(_rows(1.0), "normal", METHODS)
    assert strong.loc["C(method)", "PR(>F)"] < 0.01
    assert strong.loc["C(method):C(height)", "PR(>F)"] < 0.01
    null = anova(_rows(0.0, seed=1), "normal", METHODS)
    assert null.loc["C(method)", "PR(>F)"] > 0.01


def test_rollouts_to_reach():
    trace = [0.1, 0.3, 0.3, 0.8]
    assert rollouts_to_reach(trace, 0.25, 2) == 4
    assert rollouts_to_reach(trace, 0.9, 2) is None


def test_random_params_are_symmetric_inside_the_given_range():
    low, high = torch.zeros(48), torch.ones(48)
    params = random_params(50, torch.Generator().manual_seed(0), low=low, high=high)
    coupling = params.reshape(50, 6, 8)[:, :, 2:]
    assert torch.equal(coupling, coupling.transpose(1, 2))
    assert (coupling.diagonal(dim1=1, dim2=2) == 0).all()
    assert ((params >= 0) & (params <= 1)).all()
    assert not torch.equal(params, random_params(50, torch.Generator().manual_seed(1)))
    free = random_params(5, torch.Generator().manual_seed(0), symmetric=False)
    free = free.reshape(5, 6, 8)[:, :, 2:]
    assert not torch.equal(free, free.transpose(1, 2))


@pytest.mark.parametrize("setting, message", [
    ({"transfer_height_scales": (0.0,)}, r"experiment.transfer_height_scales=\[0.0\]"),
    ({"transfer_length_scales": ()}, "experiment.transfer_length_scales=.*positive lengths"),
    ({"top_gaits": (3, 0)}, r"top_gaits=\[3, 0\]: give one or more"),
    ({"transfer_rollouts": 0}, "experiment.transfer_rollouts=0: give a positive count")])
def test_a_bad_transfer_design_is_one_line_naming_the_key(setting, message):
    from dcgait.studies.paper import ExperimentConfig

    with pytest.raises(ValueError, match=message):
        ExperimentConfig(**setting)


def test_a_bad_screening_budget_is_one_line_naming_the_key():
    import pytest

    from dcgait.studies.paper import ExperimentConfig

    with pytest.raises(ValueError, match=r"experiment.screen.keep=9 is more than "
                                         r"experiment.screen.proposals=4"):
        ExperimentConfig(screen={"proposals": 4, "screen_rollouts": 1, "keep": 9})
    with pytest.raises(ValueError, match="experiment.screen: expected keys"):
        ExperimentConfig(screen={"proposals": 4})
    assert ExperimentConfig(baselines=False).methods() == METHODS
    assert ExperimentConfig().methods() == METHODS + BASELINES
    assert ExperimentConfig(screen={"proposals": 4, "screen_rollouts": 1, "keep": 2},
                            baselines=False).methods()[-2:] == ("graphical_model_screened",
                                                                "random_screened")


def test_efficiency_and_leave_one_morphology_out_judge_on_fresh_seeds():
    """The incumbents of the efficiency study and the gaits kept when a robot is held out
    are rolled out again on the experiment's fresh seeds (real PyBullet, a tiny budget)."""
    import yaml
    from conftest import synthetic_library

    from dcgait.evaluators import SerialEvaluator
    from dcgait.factor_graph import FactorGraph
    from dcgait.features import Discretization, FeatureSpec
    from dcgait.robot import PRESETS
    from dcgait.sim import SimConfig
    from dcgait.studies.efficiency import EFFICIENCY_METHODS
    from dcgait.studies.paper import ExperimentConfig, PaperStudy
    from dcgait.training import LabelledSet, train

    small = yaml.safe_load((Path(__file__).parents[1] / "dcgait" / "conf" / "features"
                            / "small.yaml").read_text())
    library = synthetic_library(6, robots=(PRESETS["normal"], PRESETS["tall"]))
    spec, grid = FeatureSpec(small), Discretization()
    model, _ = train(FactorGraph(spec), LabelledSet.from_library(library, spec, grid),
                     {"epochs": 5})
    config = ExperimentConfig(robots=("normal",), heights=(0.0,), rollouts=1, width=2,
                              efficiency_heights=(0.0,), efficiency_budget=8,
                              efficiency_rollouts=1, generalization_heights=(0.0,),
                              fresh_rollouts=2, screen={}, baselines=False)
    exp = PaperStudy(library, model, SerialEvaluator(SimConfig(duration=0.3, startup=0.0)),
                     config, train_config={"epochs": 5})
    traces, fresh = exp.efficiency("normal", 0.0)
    assert set(traces) == set(fresh) == set(EFFICIENCY_METHODS)
    for method in EFFICIENCY_METHODS:
        n = min(8, len(library)) if method == "retrieval" else 8  # the library has 6 gaits
        assert len(traces[method]) == n
        assert [c for c, _ in fresh[method]] == [4, n]
        assert all(np.isfinite(m) for _, m in fresh[method])

    rows = exp.leave_one_morphology_out("tall")
    assert {r["method"] for r in rows} == {"graphical_model", "random", "retrieval",
                                          "context_free", "ga", "ga_snapped"}
    assert {r["robot"] for r in rows} == {"tall"}
    assert sorted({r["seed"] for r in rows if r["phase"] == "fresh"}) == exp.fresh_seeds
    assert all(r["chosen"] for r in rows if r["phase"] == "fresh")


def test_level_spread_counts_the_levels_candidates_differ_in():
    from dcgait.studies.held_out import level_spread

    levels = torch.zeros(3, 48, dtype=torch.long)
    levels[1, :4] = 1   # differs from row 0 in 4 levels
    levels[2, :10] = 2  # from row 0 in 10, from row 1 in 10
    assert level_spread(levels) == pytest.approx((4 + 10 + 10) / 3)
    assert level_spread(levels[:1]) is None
    assert level_spread(levels[[0, 0]]) == 0.0
