"""Tests of dcgait.plans: the sampled and the adapted (damaged-preset) library plans."""

from __future__ import annotations

import pytest
import torch
import yaml
from conftest import FAST, REPO, SAMPLED, run

from dcgait.evaluators import SerialEvaluator
from dcgait.ga import RolloutFitness
from dcgait.library import DEFAULT_LIBRARY, BehaviorLibrary
from dcgait.plans import (
    adapted_plan,
    confirmation_seeds,
    ga_rollout_seeds,
    honest_seeds,
    sampled_plan,
)
from dcgait.robot import LINKS, PRESETS, SYMMETRIES, sample_morphology
from dcgait.sim import SimConfig, Terrain

LIBRARY = yaml.safe_load((REPO / "dcgait/conf/library/adapted.yaml").read_text())["library"]
ADAPTED, ADAPTED_CONFIRM = LIBRARY["adapted"], LIBRARY["confirm_rollouts"]
PAPER = BehaviorLibrary.load(DEFAULT_LIBRARY)


# -- sampled robots -----------------------------------------------------------------------


@pytest.mark.parametrize("symmetry", SYMMETRIES)
def test_sampled_robots_stay_in_range_and_keep_their_symmetry(symmetry):
    g = torch.Generator().manual_seed(0)
    robot = sample_morphology("r", g, SAMPLED["ranges"], symmetry)
    lengths = robot.lengths()
    for j, link in enumerate(LINKS):
        lo, hi = SAMPLED["ranges"][link]
        assert ((lengths[:, j] >= lo) & (lengths[:, j] <= hi)).all()
    distinct = {"symmetric": 1, "pairs": 3, "sides": 2, "free": 6}[symmetry]
    assert len({tuple(row) for row in lengths.tolist()}) == distinct
    if symmetry == "pairs":
        assert torch.equal(lengths[:3], lengths[3:])


def test_the_expanded_plan_is_150_seeded_examples_with_damaged_robots():
    plan = sampled_plan(SAMPLED)
    assert len(plan) == 150 and [s for _, _, s in plan] == list(range(150))
    damaged = [robot for robot, _, _ in plan if robot.faults]
    assert len(damaged) == 40 and all(len(r.faults) == 1 for r in damaged)
    kinds = {"locked" if r.faults[0].locked is not None else "weak" for r in damaged}
    assert kinds == {"locked", "weak"}
    assert {r.name for r in damaged[::2]} <= {f"d{i:03d}" for i in range(40)}
    assert {h for _, h, _ in plan} <= set(SAMPLED["heights"])
    asymmetric = [r for r, _, _ in plan if r.coxa[:3] != r.coxa[3:]]
    assert asymmetric  # "including asymmetric robots"
    ids = {(r.name, h) for r, h, _ in plan}
    assert len(ids) == 150
    # the same seed draws the same plan; another seed another
    assert sampled_plan(SAMPLED) == plan
    assert sampled_plan({**SAMPLED, "seed": 10})[0][0] != plan[0][0]


@pytest.mark.parametrize("change,message", [
    ({"robots": -1}, "library.sampled.robots: -1 must be an integer >= 0"),
    ({"heights_per_robot": 9}, "library.sampled.heights_per_robot: 9 must be in [1, 6]"),
    ({"symmetries": ["round"]}, "library.sampled.symmetries"),
    ({"torque_range": [0.5, 1.5]}, "library.sampled.torque_range"),
    ({"damaged_presets": ["huge"]}, "['huge'] are not presets"),
    ({"ranges": {"coxa": [0.1, 0.05], "femur": [0.02, 0.03], "tibia": [0.1, 0.2]}},
     "library.sampled.ranges.coxa"),
    ({"ranges": {"coxa": [0.0001, 0.001], "femur": [0.02, 0.03], "tibia": [0.1, 0.2]}},
     "robot.coxa of leg LF"),
    ({"extra": 1}, "library.sampled: expected keys"),
])
def test_a_bad_sampled_plan_names_the_key(change, message):
    with pytest.raises(ValueError) as err:
        sampled_plan({**SAMPLED, **change})
    assert message in str(err.value)


# -- the adapted plan ---------------------------------------------------------------------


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
        chosen_at = example.ga["honest"]["selection_reward"]
        assert chosen_at == max(confirmed["warm_start"], confirmed["adapted"])
        if confirmed["kept"] == "warm_start":
            assert example.params == warm.params
        fitness = RolloutFitness(SerialEvaluator(sim), example.morphology,
                                 Terrain(obstacle_height=0.0),
                                 confirmation_seeds(example.seed, 2 + ADAPTED_CONFIRM)[2:])
        assert float(fitness(example.params_tensor()[None])[0]) == chosen_at
        assert set(fitness.seeds).isdisjoint(ga_rollout_seeds(example.seed, 50))
        # the stored reward: the kept gait again, on seeds no choice saw
        judged = RolloutFitness(SerialEvaluator(sim), example.morphology,
                                Terrain(obstacle_height=0.0), honest_seeds(example.seed, 8))
        assert float(judged(example.params_tensor()[None])[0]) == example.reward
        assert example.ga["honest"]["rollouts"] == 8
        assert set(judged.seeds).isdisjoint(fitness.seeds + ga_rollout_seeds(example.seed, 50))
        # ga=tiny re-selects among its 2 fittest on the 2 seeds before the confirmation's
        assert len(example.ga["reselected"]["fresh"]) == 2
    assert "2 of 2 entries done" in run("build_library.py", *args,
                                        f"hydra.run.dir={tmp_path}/b").stdout


def test_an_older_library_is_judged_on_seeds_of_its_own_in_place(tmp_path):
    lib = tmp_path / "lib.json"
    args = ["ga=tiny", f"library.path={lib}", f"library.checkpoint_dir={tmp_path}/ck",
            "library.only_robot=normal", "library.only_height=0.0", *FAST]
    out = run("build_library.py", *args, "library.honest_rollouts=0",
              f"hydra.run.dir={tmp_path}/a")
    assert out.returncode == 0, out.stderr[-2000:]
    before = BehaviorLibrary.load(lib)
    assert all("honest" not in ex.ga for ex in before)
    out = run("build_library.py", *args, "library.honest_rollouts=3",
              f"hydra.run.dir={tmp_path}/b")
    assert out.returncode == 0, out.stderr[-2000:]
    after = BehaviorLibrary.load(lib)
    assert after.ids() == before.ids()  # in place: studies index gaits by their order
    sim = SimConfig(duration=0.5, startup=0.1, settle=0.05)  # as FAST
    for old, new in zip(before, after):
        assert new.params == old.params and new.ga["honest"]["selection_reward"] == old.reward
        judged = RolloutFitness(SerialEvaluator(sim), new.morphology,
                                Terrain(obstacle_height=0.0), honest_seeds(new.seed, 3))
        assert float(judged(new.params_tensor()[None])[0]) == new.reward
    assert "honest_rewards" in after.provenance
    with pytest.raises(ValueError, match="library.honest_rollouts=0: expected 1..100"):
        honest_seeds(0, 0)


def test_builds_write_beside_the_user_and_never_collide_or_touch_the_package(tmp_path):
    data = REPO / "dcgait" / "data"
    before = {p.name: p.stat().st_mtime_ns for p in data.iterdir()}
    args = ["ga=tiny", "library.only_robot=normal", "library.only_height=0.0",
            "library.honest_rollouts=1", *FAST]
    first = run("build_library.py", *args, f"hydra.run.dir={tmp_path}/a", cwd=tmp_path)
    assert first.returncode == 0, first.stderr[-2000:]
    assert BehaviorLibrary.load(tmp_path / "library.json").ids() == [
        "normal_h0.000_s0", "normal_h0.000_s1"]
    # other GA settings into another file, from the same folder: its own GA checkpoints
    other = run("build_library.py", *args, "ga.mutation_rate=0.3", "library.path=other.json",
                f"hydra.run.dir={tmp_path}/b", cwd=tmp_path)
    assert other.returncode == 0, other.stderr[-2000:]
    assert len(BehaviorLibrary.load(tmp_path / "other.json")) == 2
    assert len(list((tmp_path / "checkpoints" / "library").glob("normal_h0.000_s0_*.pt"))) == 2
    assert {p.name: p.stat().st_mtime_ns for p in data.iterdir()} == before
