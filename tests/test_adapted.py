"""The damage adaptation library: a GA warm-started from the intact robot's gait, and the plan
of damaged presets it runs over."""

from __future__ import annotations

import pytest
import torch
import yaml
from test_ga import CONFIG, HI, LO, TARGET, quadratic
from test_scripts import FAST, REPO, run

from dcgait.evaluators import SerialEvaluator
from dcgait.ga import GAConfig, RolloutFitness, SteadyStateGA
from dcgait.library import DEFAULT_LIBRARY, BehaviorLibrary
from dcgait.plans import adapted_plan, confirmation_seeds, ga_rollout_seeds
from dcgait.robot import PRESETS
from dcgait.sim import SimConfig, Terrain

LIBRARY = yaml.safe_load((REPO / "conf/library/adapted.yaml").read_text())["library"]
ADAPTED, ADAPTED_CONFIRM = LIBRARY["adapted"], LIBRARY["confirm_rollouts"]
PAPER = BehaviorLibrary.load(DEFAULT_LIBRARY)

# -- the warm-started GA -------------------------------------------------------------------


def test_a_warm_start_is_the_first_member_and_its_mutants_the_rest():
    start = LO + 0.7 * (HI - LO)
    ga = SteadyStateGA(quadratic, GAConfig(population=20, generations=0, offspring=5,
                                           rollouts=1), seed=0, initial=start)
    ga.run(progress=False)
    assert torch.equal(ga.population[0], start)
    moved = (ga.population[1:] != start).sum(dim=1)
    # each mutant changes a few genes (rate 0.15 of 48), none leaves the ranges
    assert (moved >= 1).float().mean() > 0.9 and moved.float().mean() < 16
    assert ((ga.population >= LO) & (ga.population <= HI)).all()
    assert not torch.equal(ga.population[1], ga.population[2])


def test_a_warm_start_is_never_lost_and_starts_ahead_of_a_cold_run():
    near = LO + 0.32 * (HI - LO)  # close to the optimum at 0.3
    warm = SteadyStateGA(quadratic, CONFIG, seed=0, initial=near)
    best, score = warm.run(progress=False)
    assert score >= float(quadratic(near[None])[0])
    cold = SteadyStateGA(quadratic, CONFIG, seed=0)
    cold.run(progress=False)
    assert warm.history[0]["best"] > cold.history[-1]["best"]
    assert torch.equal(SteadyStateGA(quadratic, CONFIG, seed=0, initial=near).run(
        progress=False)[0], best)
    assert (best - TARGET).abs().max() < (near - TARGET).abs().max() + 1e-12


@pytest.mark.parametrize("initial,message", [
    (torch.zeros(47), "expected k x 48 gaits"),
    (torch.zeros(21, 48), "1 <= k <= ga.population=20"),
    (HI + 1.0, "outside the parameter ranges"),
])
def test_a_bad_warm_start_is_one_line(initial, message):
    with pytest.raises(ValueError, match=message):
        SteadyStateGA(quadratic, CONFIG, initial=initial)


# -- the plan ------------------------------------------------------------------------------


def test_the_adapted_plan_is_every_preset_and_height_with_seeded_faults():
    plan = adapted_plan(ADAPTED, PAPER)
    per_cell = ADAPTED["faults_per_cell"]
    assert len(plan) == len(ADAPTED["presets"]) * len(ADAPTED["heights"]) * per_cell == 120
    assert [s for _, _, s, _ in plan] == list(range(1000, 1120))
    for robot, height, _, warm in plan:
        assert len(robot.faults) == 1 and robot.name.startswith("a")
        assert robot.intact == PRESETS[warm.morphology.name].with_faults([], robot.name)
        # the warm start is the best of the paper's gaits for that robot and height
        assert warm.obstacle_height == height and warm.reward == max(
            ex.reward for ex in PAPER.select(warm.morphology.name, height))
    faults = [robot.faults[0] for robot, _, _, _ in plan]
    assert {f.joint for f in faults} == {"coxa", "femur", "tibia"} and len({f.leg for f in
                                                                            faults}) == 6
    assert {f.locked is None for f in faults} == {True, False}
    assert adapted_plan(ADAPTED, PAPER) == plan
    assert adapted_plan({**ADAPTED, "seed": 12}, PAPER)[0][0] != plan[0][0]


@pytest.mark.parametrize("change,message", [
    ({"faults_per_cell": 0}, "library.adapted.faults_per_cell: 0 must be an integer >= 1"),
    ({"presets": ["huge"]}, "library.adapted.presets"),
    ({"heights": [0.0, 0.5]}, "library.adapted.heights"),
    ({"torque_range": [0.0, 2.0]}, "library.adapted.torque_range"),
    ({"heights": [0.015]}, "no normal gait at 0.015 m to adapt from"),
    ({"first_seed": -1}, "library.adapted.first_seed"),
])
def test_a_bad_adapted_plan_names_the_key(change, message):
    with pytest.raises(ValueError, match=message):
        adapted_plan({**ADAPTED, **change}, PAPER)


def test_build_the_adapted_library_from_the_intact_gaits(tmp_path):
    lib = tmp_path / "adapted.json"
    args = ["library=adapted", "ga=tiny", f"library.path={lib}",
            f"library.checkpoint_dir={tmp_path}/ck", "library.adapted.presets=[normal]",
            "library.adapted.heights=[0.0]", "library.adapted.faults_per_cell=2", *FAST]
    out = run("build_library.py", *args, f"hydra.run.dir={tmp_path}/a")
    assert out.returncode == 0, out.stderr[-2000:]
    library = BehaviorLibrary.load(lib)
    plan = adapted_plan({**ADAPTED, "presets": ["normal"], "heights": [0.0],
                         "faults_per_cell": 2}, PAPER)
    assert [ex.morphology for ex in library] == [robot for robot, _, _, _ in plan]
    warm = plan[0][3]
    assert all(ex.ga["warm_start"] == warm.id for ex in library)
    # the better of the GA's best and the intact gait on fresh seeds is kept, at its median
    sim = SimConfig(duration=0.5, startup=0.1, settle=0.05)  # as FAST
    for example in library:
        confirmed = example.ga["confirmed"]
        assert confirmed["rollouts"] == ADAPTED_CONFIRM
        assert example.reward == max(confirmed["warm_start"], confirmed["adapted"])
        if confirmed["kept"] == "warm_start":
            assert example.params == warm.params
        fitness = RolloutFitness(SerialEvaluator(sim), example.morphology,
                                 Terrain(obstacle_height=0.0),
                                 confirmation_seeds(example.seed, 2 + ADAPTED_CONFIRM)[2:])
        assert float(fitness(example.params_tensor()[None])[0]) == example.reward
        assert set(fitness.seeds).isdisjoint(ga_rollout_seeds(example.seed, 50))
        # ga=tiny re-selects among its 2 fittest on the 2 seeds before the confirmation's
        assert len(example.ga["reselected"]["fresh"]) == 2
    assert "2 of 2 entries done" in run("build_library.py", *args,
                                        f"hydra.run.dir={tmp_path}/b").stdout
