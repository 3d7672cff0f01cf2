"""Tests of dcgait.sim: terrain, rollouts, rewards, and robots with failed joints."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from dcgait.cpg import param_bounds, tripod_params
from dcgait.robot import HIP_MOUNTS, PRESETS, Morphology
from dcgait.sim import (
    FELL_REWARD,
    RolloutResult,
    SimConfig,
    Terrain,
    World,
    cpg_targets,
    foot_depth,
    initial_posture,
    perturbation,
    reward,
    rollout,
    slew_limit,
)

NORMAL = PRESETS["normal"]
SHORT = SimConfig(duration=1.0, startup=0.0)
#: A higher step than the tripod's (b = 1.25 instead of 0.6, a = 4): found by a grid search
#: over (a, b) with the tripod coupling on 0.05 m obstacles (README, "Obstacles").
HIGH_STEP = tripod_params().clone()
HIGH_STEP[0::8], HIGH_STEP[1::8] = 4.0, 1.25


def test_reward_is_eq_4():
    assert reward(0.0, 1.0) == 1.0
    assert reward(0.04, 0.5) == pytest.approx(0.5 - 0.5 * 0.2)
    assert reward(-0.04, 0.5) == reward(0.04, 0.5)
    assert reward(0.0, -0.3) == -0.3


@pytest.mark.parametrize("height", [-0.01, 0.11, float("nan")])
def test_terrain_rejects_heights_outside_the_range(height):
    with pytest.raises(ValueError, match="terrain.obstacle_height"):
        Terrain(obstacle_height=height)


def test_sim_config_checks_rates():
    with pytest.raises(ValueError, match="multiple of"):
        SimConfig(control_hz=100, physics_hz=240)


def test_same_seed_is_bit_identical_and_seeds_differ():
    terrain = Terrain(obstacle_height=0.02)
    a = rollout(NORMAL, terrain, tripod_params(), seed=3, config=SHORT)
    b = rollout(NORMAL, terrain, tripod_params(), seed=3, config=SHORT)
    c = rollout(NORMAL, terrain, tripod_params(), seed=4, config=SHORT)
    assert a == b
    assert (c.x_dist, c.y_dist) != (a.x_dist, a.y_dist)


def test_restored_world_equals_fresh_world():
    terrain = Terrain(obstacle_height=0.03)
    targets = cpg_targets(tripod_params().repeat(2, 1), [5, 6], NORMAL, terrain, SHORT)
    world = World(NORMAL, terrain, SHORT)
    try:
        first = world.run(targets[0], 5)
        world.run(targets[1], 6)
        assert world.run(targets[0], 5) == first
    finally:
        world.close()


def test_perturbations_are_seeded_and_bounded():
    terrain = Terrain(obstacle_height=0.05)
    assert perturbation(7, terrain) == perturbation(7, terrain)
    draws = [perturbation(s, terrain) for s in range(50)]
    assert all(terrain.friction - terrain.friction_band <= d.friction <= terrain.friction
               for d in draws)
    assert all(max(map(abs, d.row_shift)) <= terrain.jitter for d in draws)
    assert len({d.friction for d in draws}) == 50


def test_nan_targets_fall_with_the_penalty():
    world = World(NORMAL, Terrain(), SHORT)
    try:
        targets = np.full((SHORT.steps + 1, 18), np.nan)
        result = world.run(targets, 0)
    finally:
        world.close()
    assert result.fell and result.reward == FELL_REWARD
    assert math.isfinite(result.x_dist) and math.isfinite(result.y_dist)


def test_flipped_robot_falls_with_the_penalty():
    world = World(NORMAL, Terrain(), SHORT)
    try:
        p = world.p
        world.reset(perturbation(0, world.terrain))
        p.resetBasePositionAndOrientation(world.robot, [0, 0, 0.3],
                                          p.getQuaternionFromEuler([math.pi, 0, 0]),
                                          physicsClientId=world.client)
        world.state = p.saveState(physicsClientId=world.client)
        targets = cpg_targets(tripod_params().reshape(1, 48), [0], NORMAL, world.terrain, SHORT)
        result = world.run(targets[0], 0)
    finally:
        world.close()
    assert result.fell and result.reward == FELL_REWARD and result.time < SHORT.duration


def test_extreme_parameters_never_raise():
    lo, hi = param_bounds()
    g = torch.Generator().manual_seed(0)
    params = torch.cat([lo[None], hi[None], (lo + hi)[None] / 2,
                        lo + torch.rand(3, 48, generator=g, dtype=torch.float64) * (hi - lo)])
    from dcgait.evaluators import SerialEvaluator

    results = SerialEvaluator(SHORT).evaluate(NORMAL, Terrain(obstacle_height=0.05), params,
                                              list(range(6)))
    assert all(isinstance(r, RolloutResult) and math.isfinite(r.reward) for r in results)


def test_out_of_range_parameters_are_a_clear_error():
    params = tripod_params().clone()
    params[9] = 7.0
    with pytest.raises(ValueError, match=r"params\[0, 9\] \(b1\) = 7.0 is outside \[0.0, 2.5\]"):
        rollout(NORMAL, Terrain(), params, seed=0, config=SHORT)


def test_slew_limit_caps_each_step():
    t = torch.tensor([[[0.0], [1.0], [1.0], [-1.0]]])
    out = slew_limit(t, 0.3)
    assert torch.allclose(out[0, :, 0], torch.tensor([0.0, 0.3, 0.6, 0.3]))


def test_tripod_walks_forward_on_flat_ground():
    result = rollout(NORMAL, Terrain(), tripod_params(), seed=0)
    assert result.y_dist >= 0.3 and abs(result.x_dist) <= 0.1 and not result.fell


def test_most_random_gaits_do_not_walk():
    from dcgait.evaluators import SerialEvaluator

    lo, hi = param_bounds()
    g = torch.Generator().manual_seed(0)
    params = lo + torch.rand(32, 48, generator=g, dtype=torch.float64) * (hi - lo)
    results = SerialEvaluator().evaluate(NORMAL, Terrain(), params, [0] * 32)
    walking = [r.y_dist >= 0.3 and abs(r.x_dist) <= 0.1 for r in results]
    assert sum(walking) < len(walking) / 2


def _front_feet_y(morphology):
    # nominal +Y of the front feet relative to the body centre
    reach = morphology.coxa[0] + morphology.femur[0]
    return HIP_MOUNTS[0][1] + reach * math.sin(HIP_MOUNTS[3][2])


def test_obstacles_stop_the_tripod_but_not_a_higher_step():
    terrain = Terrain(obstacle_height=0.05)
    seeds = [0, 1, 2]
    from dcgait.evaluators import SerialEvaluator

    ev = SerialEvaluator()
    low = np.median([r.y_dist for r in ev.evaluate(NORMAL, terrain, tripod_params().repeat(3, 1),
                                                   seeds)])
    high = np.median([r.y_dist for r in ev.evaluate(NORMAL, terrain, HIGH_STEP.repeat(3, 1),
                                                    seeds)])
    front = _front_feet_y(NORMAL)
    # the tripod's front feet never get onto the first row; the higher step's get past it
    assert low + front < terrain.first_row
    assert high + front > terrain.first_row + terrain.depth


def test_urdf_files_survive_workers_racing_to_write_the_same_robot(tmp_path):
    """Pool workers write a robot's URDF at the same time (sim.urdf_path): none may fail, see
    half a file or leave a temporary behind. (A shared temporary name failed 5 times in 5.)"""
    from concurrent.futures import ThreadPoolExecutor

    from dcgait._io import atomic_write_text

    for attempt in range(5):
        path = tmp_path / str(attempt) / "robot.urdf"
        texts = [f"<robot name='{k}'/>\n" * 2000 for k in range(16)]
        with ThreadPoolExecutor(8) as pool:
            list(pool.map(atomic_write_text, [path] * len(texts), texts))
        assert path.read_text() in texts
        assert [p.name for p in path.parent.iterdir()] == ["robot.urdf"]


# -- failed joints: locked and weak joints in simulation ----------------------------------


def _joint_angles_during(robot: Morphology, params: torch.Tensor, steps: int = 120):
    """Joint angles (18) after every control step of a real PyBullet rollout."""
    config = SimConfig(duration=steps / 120, startup=0.0, settle=0.05)
    terrain = Terrain()
    targets = cpg_targets(params.reshape(1, 48), [0], robot, terrain, config)[0]
    world = World(robot, terrain, config)
    p, c = world.p, world.client
    angles = []
    try:
        for target in targets:
            world.command(target.tolist())
            for _ in range(config.physics_hz // config.control_hz):
                p.stepSimulation(physicsClientId=c)
            angles.append([s[0] for s in p.getJointStates(world.robot, world.joints,
                                                          physicsClientId=c)])
    finally:
        world.close()
    return targets, torch.tensor(angles)


def test_a_locked_joint_holds_its_angle_while_the_others_walk():
    robot = NORMAL.with_faults(["LM.femur:locked:0.6"], "locked")
    targets, angles = _joint_angles_during(robot, tripod_params())
    femur = 1 * 3 + 1  # leg LM, femur
    assert (targets[:, femur] == 0.6).all()
    assert (angles[:, femur] - 0.6).abs().max() < 0.02
    assert angles[:, 0 * 3 + 1].max() - angles[:, 0 * 3 + 1].min() > 0.2  # LF femur swings


def test_a_weak_joint_cannot_follow_its_targets():
    femur = 4 * 3 + 1  # leg RM

    def tracking_error(robot):
        targets, angles = _joint_angles_during(robot, tripod_params(), steps=240)
        return float((angles[:, femur] - torch.as_tensor(targets)[:, femur]).abs().mean())

    intact = tracking_error(NORMAL)
    # 2 % of 3 N m cannot carry the stance load (~0.2 N m); 10 % can
    assert tracking_error(NORMAL.with_faults(["RM.femur:torque:0.02"], "weak")) > 3 * intact
    assert tracking_error(NORMAL.with_faults(["RM.femur:torque:0.1"], "weak")) < 1.5 * intact


def test_a_locked_leg_starts_where_it_is_locked_and_the_body_above_the_lowest_foot():
    down = NORMAL.with_faults(["LB.femur:locked:-0.3"], "down")
    posture = initial_posture(down)
    assert float(posture[2, 1]) == -0.3 and float(posture[0, 1]) == 0.0
    # a femur pressed down lowers that foot below the others: the body must spawn higher
    import math

    femur, tibia = NORMAL.femur[2], NORMAL.tibia[2]
    assert foot_depth(down, posture) == pytest.approx(
        femur * math.sin(0.3) + tibia * math.cos(0.3), abs=1e-12)
    assert foot_depth(down, posture) > foot_depth(NORMAL, initial_posture(NORMAL)) == \
        pytest.approx(tibia)


# -- faults as field tests inflict them, and the duty-factor descriptor --------------------


@pytest.fixture(scope="module")
def intact_rollout():
    return rollout(NORMAL, Terrain(), tripod_params(), seed=0)


@pytest.mark.parametrize("fault", ["LM:missing", "LM.tibia:short:0.5", "LM.femur:passive"])
def test_every_new_fault_changes_the_rollout(fault, intact_rollout):
    damaged = rollout(NORMAL.with_faults([fault], "d"), Terrain(), tripod_params(), seed=0)
    # the damaged leg's contacts change: gone, hanging above the ground, or folded under load
    assert abs(damaged.duty_factors[1] - intact_rollout.duty_factors[1]) > 0.15
    assert abs(damaged.reward - intact_rollout.reward) > 0.1


def test_a_missing_leg_never_touches_the_ground():
    robot = NORMAL.with_faults(["LM:missing"], "d")
    terrain = Terrain(obstacle_height=0.02)
    targets = cpg_targets(tripod_params().repeat(2, 1), [0, 1], robot, terrain, SimConfig())
    world = World(robot, terrain, SimConfig())
    p, c = world.p, world.client
    stump = world.joints[world.columns.index(3)]  # leg LM's coxa: its link is all that is left
    touches = []

    def record(_k):
        touches.extend(pt for pt in p.getContactPoints(bodyA=world.robot, physicsClientId=c)
                       if stump in (pt[3], pt[4]))
    try:
        assert world.feet[1] is None and len(world.joints) == 16
        assert p.getNumJoints(world.robot, physicsClientId=c) == 5 * 4 + 1
        results = [world.run(t, s, on_step=record) for t, s in zip(targets, [0, 1])]
    finally:
        world.close()
    assert not touches and all(r.duty_factors[1] == 0.0 and not r.fell for r in results)
    assert all(min(r.duty_factors[i] for r in results) > 0.2 for i in (0, 2, 3, 4, 5))


def test_an_unpowered_joint_gets_no_motor_force():
    world = World(NORMAL.with_faults(["LB.femur:passive", "LM.femur:locked:0.1"], "d"),
                  Terrain(), SHORT)
    try:
        forces = world.forces
    finally:
        world.close()
    assert forces[2 * 3 + 1] == 0.0 and forces[1 * 3 + 1] > forces[0] > 0.0


def test_the_tripod_duty_factors_are_those_of_a_rocking_tripod():
    """On the normal robot the tripod's feet touch the ground (a contact point carrying a
    normal force) for 0.29-0.43 of the scored window, less than the half cycle its femur
    targets keep a foot down (0.50): the body rocks over diagonal pairs and the stance
    tripod's front and back feet unload (their tips rise up to ~1.5 cm mid-stance)."""
    from dcgait.evaluators import SerialEvaluator

    rewards, duty = SerialEvaluator().evaluate_descriptors(
        NORMAL, Terrain(), tripod_params().repeat(8, 1), list(range(8)))
    assert duty.shape == (8, 6) and (rewards > 0.3).all()
    assert ((duty >= 0.25) & (duty <= 0.5)).all()
    # the middle legs carry the most, the front legs the least
    legs = duty.mean(0)
    assert legs[[1, 4]].min() > legs[[0, 2, 3, 5]].max()


@pytest.mark.xfail(strict=True, reason="measured 0.29-0.43 over 8 rollouts: a stance foot "
                   "unloads while the body rocks (see the test above); a foot tip within 5 mm of "
                   "the ground gives 0.46-0.61 (4 rollouts), but that is not contact")
def test_the_tripod_duty_factors_are_within_0_4_and_0_7():
    from dcgait.evaluators import SerialEvaluator

    _, duty = SerialEvaluator().evaluate_descriptors(
        NORMAL, Terrain(), tripod_params().repeat(8, 1), list(range(8)))
    assert ((duty >= 0.4) & (duty <= 0.7)).all()


def test_a_leg_held_up_has_a_duty_factor_near_0():
    # the CPG lifts a foot only in the upper half of its cycle, so a leg held up is a femur
    # locked lifted (0.6 rad raises the LM foot ~5 cm)
    from dcgait.evaluators import SerialEvaluator

    robot = NORMAL.with_faults(["LM.femur:locked:0.6"], "lifted")
    _, duty = SerialEvaluator().evaluate_descriptors(robot, Terrain(),
                                                      tripod_params().repeat(4, 1), range(4))
    assert (duty[:, 1] <= 0.05).all() and (duty[:, [0, 2, 3, 4, 5]].mean(0) > 0.2).all()
