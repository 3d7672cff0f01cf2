"""Failed joints: the fault model, its URDF and simulation, and the damage features."""

from __future__ import annotations

import json
import os
import subprocess
import textwrap

import pytest
import torch
import yaml
from conftest import synthetic_levels, synthetic_library
from test_export import ISOLATED, ROOT, TORCH_SITE

from dcgait.cpg import param_bounds, tripod_params
from dcgait.export import RobotInference, export_torchscript, query_beams
from dcgait.factor_graph import FactorGraph, save_checkpoint, train
from dcgait.features import Discretization, FeatureSpec, LabelledSet
from dcgait.library import BehaviorLibrary, Example, LibraryError
from dcgait.robot import PRESETS, JointFault, Morphology, render_urdf
from dcgait.sim import SimConfig, Terrain, World, cpg_targets, foot_depth, initial_posture

NORMAL = PRESETS["normal"]
SMALL = yaml.safe_load((ROOT / "conf/features/small.yaml").read_text())
DAMAGE = {"torque": [0.0, 0.03], "locked_angle": [0.0, 0.5]}
SMALL_DAMAGE = {**SMALL, "context": {**SMALL["context"], "damage": DAMAGE}}


# -- the fault model ----------------------------------------------------------------------


def test_faults_parse_validate_and_round_trip():
    robot = NORMAL.with_faults(["LM.femur:locked:0.3", {"leg": 3, "joint": "tibia",
                                                        "torque": 0.25}], "hurt")
    assert [f.to_dict() for f in robot.faults] == [
        {"leg": "LM", "joint": "femur", "locked": 0.3},
        {"leg": "RF", "joint": "tibia", "torque": 0.25}]
    assert Morphology(**robot.to_dict()) == robot
    assert "faults" not in NORMAL.to_dict()  # intact robots keep the paper's file format
    assert robot.intact == Morphology("hurt", NORMAL.coxa, NORMAL.femur, NORMAL.tibia)
    table = robot.actuation()
    assert table.shape == (6, 3, 2)
    assert table[1, 1].tolist() == [0.0, 0.3] and table[3, 2].tolist() == [0.25, 0.0]
    assert float(table[..., 0].sum()) == pytest.approx(16.25)
    limits = robot.joint_limits()
    assert limits[1, 1].tolist() == [0.3, 0.3] and limits[0, 2].tolist() == [-1.6, 1.6]


@pytest.mark.parametrize("fault,message", [
    ("XX.femur:locked:0.1", "damage.leg='XX'"),
    ("LM.knee:locked:0.1", "damage.joint='knee' of leg LM"),
    ("LM.femur:locked:2.0", "damage LM.femur: locked=2.0 is not an angle in the joint's limits"),
    ("LM.femur:torque:1.0", "damage LM.femur: torque=1.0 is not a fraction in (0, 1)"),
    ("LM.femur:torque:0", "torque=0.0 is not a fraction"),
    ("LM.femur:broken:1", "write <leg>.<joint>:locked:<rad>"),
    ("LM.femur:locked:x", "'x' is not a number"),
    ({"leg": "LM", "joint": "femur"}, "give either locked=<angle rad> or torque=<fraction>"),
    ({"leg": "LM", "joint": "femur", "locked": 0.1, "torque": 0.5}, "give either"),
])
def test_a_bad_fault_names_the_joint_and_the_fix(fault, message):
    with pytest.raises(ValueError, match=None) as err:
        NORMAL.with_faults([fault])
    assert message in str(err.value) and "\n" not in str(err.value)


def test_one_fault_per_joint_and_a_list_of_faults():
    with pytest.raises(ValueError, match="LM.femur has more than one fault"):
        NORMAL.with_faults(["LM.femur:locked:0.1", "LM.femur:torque:0.5"])
    with pytest.raises(ValueError, match="expected a list of faults"):
        Morphology("x", NORMAL.coxa, NORMAL.femur, NORMAL.tibia, "LM.femur:locked:0.1")


def test_the_urdf_of_a_damaged_robot_locks_and_weakens_its_joints(tmp_path):
    import shutil
    import xml.etree.ElementTree as ET

    robot = NORMAL.with_faults(["LM.femur:locked:0.3", "RF.tibia:torque:0.25"], "hurt")
    text = render_urdf(robot)
    joints = {j.get("name"): j.find("limit").attrib for j in ET.fromstring(text).iter("joint")
              if j.find("limit") is not None}
    assert joints["leg1_femur"]["lower"] == joints["leg1_femur"]["upper"] == "0.3"
    assert float(joints["leg3_tibia"]["effort"]) == pytest.approx(0.75)
    assert joints["leg0_femur"] == {"lower": "-1.2", "upper": "1.2", "effort": "3.0",
                                    "velocity": "8.0"}
    assert render_urdf(robot.intact) == render_urdf(Morphology(
        "hurt", NORMAL.coxa, NORMAL.femur, NORMAL.tibia))
    if shutil.which("check_urdf"):
        (tmp_path / "hurt.urdf").write_text(text)
        out = subprocess.run(["check_urdf", str(tmp_path / "hurt.urdf")], capture_output=True,
                             text=True)
        assert out.returncode == 0, out.stderr


# -- simulation ----------------------------------------------------------------------------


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


# -- library entries -----------------------------------------------------------------------


def test_library_entries_keep_their_faults(tmp_path):
    robot = NORMAL.with_faults(["LM.femur:locked:0.3"], "hurt")
    ex = Example("hurt_h0.000_s0", "walk", {"obstacle_height": 0.0}, robot,
                 tuple(tripod_params().tolist()), 0.2)
    BehaviorLibrary([ex]).save(tmp_path / "lib.json")
    assert BehaviorLibrary.load(tmp_path / "lib.json")[0].morphology == robot
    doc = json.loads((tmp_path / "lib.json").read_text())
    doc["examples"][0]["morphology"]["faults"] = [{"leg": "LM", "joint": "femur",
                                                   "locked": 9.0}]
    (tmp_path / "bad.json").write_text(json.dumps(doc))
    with pytest.raises(LibraryError, match=r"examples\[0\] \(hurt_h0.000_s0\).morphology: "
                                           r"damage LM.femur: locked=9.0"):
        BehaviorLibrary.load(tmp_path / "bad.json")


# -- damage features -----------------------------------------------------------------------


def test_damage_features_mark_the_failed_joints_only():
    spec = FeatureSpec(SMALL_DAMAGE)
    assert spec.counts[3] == FeatureSpec(SMALL).counts[3] + 18 * 4
    names = spec.features["context"]
    robot = NORMAL.with_faults(["LM.femur:locked:0.6", "RF.tibia:torque:0.02"], "hurt")
    on = {names[i].name for i in spec.context_features(robot, 0.0, "walk").nonzero()
          .flatten().tolist() if i in set(sum((v for k, v in spec.context_groups().items()
                                               if k.startswith("damage")), []))}
    assert on == {"LM.femur.torque<=0", "LM.femur.torque<=0.03", "LM.femur.locked>=0",
                  "LM.femur.locked>=0.5", "RF.tibia.torque<=0.03"}
    intact = spec.context_features(robot.intact, 0.0, "walk")
    assert intact[len(FeatureSpec(SMALL).features["context"]):].sum() == 0
    # the spec without damage features sees no difference
    blind = FeatureSpec(SMALL)
    assert torch.equal(blind.context_features(robot, 0.0, "walk"),
                       blind.context_features(robot.intact, 0.0, "walk"))


def test_damage_specs_round_trip_and_the_paper_spec_has_no_damage_key():
    spec = FeatureSpec(SMALL_DAMAGE)
    assert FeatureSpec.from_dict(spec.to_dict()) == spec
    assert "damage" not in FeatureSpec(SMALL).to_dict()["context"]
    expanded = yaml.safe_load((ROOT / "conf/features/expanded.yaml").read_text())
    assert FeatureSpec(expanded).counts == (2, 180, 48, 366)
    with pytest.raises(ValueError, match="features.context.damage: expected a mapping"):
        FeatureSpec({**SMALL, "context": {**SMALL["context"], "damage": {"angle": [0.1]}}})
    with pytest.raises(ValueError, match="features.context.damage.torque: 'x' is not"):
        FeatureSpec({**SMALL, "context": {**SMALL["context"], "damage": {"torque": ["x"]}}})


def _damaged_library(n: int = 60, seed: int = 0) -> BehaviorLibrary:
    """Synthetic examples whose rule has a damage term: a leg with a locked femur gets its
    amplitude ``a`` at level 18 (it cannot lift, so the rule says: swing wide)."""
    g = torch.Generator().manual_seed(seed)
    low, high = param_bounds()
    intact = synthetic_library(n // 2, seed=seed, robots=(NORMAL, PRESETS["tall"]))
    library = BehaviorLibrary([Example(f"intact_{ex.id}", ex.behavior, ex.terrain,
                                       ex.morphology, ex.params, ex.reward) for ex in intact])
    for i in range(n - n // 2):
        leg = int(torch.randint(6, (1,), generator=g))
        base = (NORMAL, PRESETS["tall"])[i % 2]
        robot = base.with_faults([JointFault(leg, "femur", locked=0.6)], f"d{i}")
        height = 0.01 * int(torch.randint(6, (1,), generator=g))
        levels = synthetic_levels(robot.lengths(), height)
        levels[8 * leg] = 18
        params = torch.clamp(low + levels * (high - low) / 20, low, high)
        library.add(Example(f"d{i}_h{height:.3f}", "walk", {"obstacle_height": height}, robot,
                            tuple(params.tolist()), 0.0))
    return library


@pytest.fixture(scope="module")
def damage_model():
    spec = FeatureSpec(SMALL_DAMAGE)
    discretization = Discretization(spec.levels)
    data = LabelledSet.from_library(_damaged_library(), spec, discretization)
    model, _ = train(FactorGraph(spec), data, {"epochs": 300, "lr": 0.05}, seed=0)
    return model, discretization


def test_a_model_with_damage_features_learns_how_damage_changes_the_gait(damage_model):
    model, discretization = damage_model
    robot = NORMAL.with_faults(["RM.femur:locked:0.6"], "hurt")
    params, _ = query_beams(model, robot, 0.02)
    intact, _ = query_beams(model, robot.intact, 0.02)
    levels, intact_levels = discretization.to_levels(params[0]), discretization.to_levels(
        intact[0])
    assert int(levels[8 * 4]) == 18  # RM's amplitude follows the damage rule
    assert int(intact_levels[8 * 4]) == int(synthetic_levels(NORMAL.lengths(), 0.02)[32])
    # the other legs are unchanged
    same = [j for j in range(48) if j != 32]
    assert torch.equal(levels[same], intact_levels[same])


def test_the_robot_module_takes_the_damage_in_a_fresh_process(damage_model, tmp_path):
    model, discretization = damage_model
    checkpoint = save_checkpoint(tmp_path / "model.pt", model, discretization, {"t": 1})
    out, _ = export_torchscript(checkpoint, tmp_path / "robot_inference.pt")
    robot = NORMAL.with_faults(["RM.femur:locked:0.6"], "hurt")
    expected = query_beams(RobotInference(model, discretization), robot, 0.02)[0]
    torch.save({"lengths": robot.lengths()[None], "height": torch.tensor([0.02]),
                "actuation": robot.actuation()[None]}, tmp_path / "inputs.pt")
    code = textwrap.dedent(f"""
        import sys, warnings
        sys.path.append({TORCH_SITE!r})
        import torch
        warnings.simplefilter("ignore", DeprecationWarning)
        assert "dcgait" not in sys.modules
        x = torch.load("inputs.pt")
        module = torch.jit.load("robot_inference.pt")
        behavior = torch.zeros(1, dtype=torch.long)
        damaged = module(x["lengths"], x["height"], behavior, x["actuation"])[0]
        intact = module(x["lengths"], x["height"], behavior)[0]
        torch.save({{"damaged": damaged, "intact": intact}}, "outputs.pt")
        """)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    run = subprocess.run(ISOLATED + [code], cwd=tmp_path, env=env, capture_output=True,
                         text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    got = torch.load(tmp_path / "outputs.pt")
    assert torch.equal(got["damaged"][0], expected)
    assert not torch.equal(got["damaged"], got["intact"])
