"""Tests of dcgait.robot: morphologies, presets, URDFs, leg features and joint faults."""

from __future__ import annotations

import math
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import pytest
import torch
from conftest import NORMAL

from dcgait.kinematics import analytic_leg_features, foot_chains, leg_features, nominal_posture
from dcgait.robot import (
    LEG_NAMES,
    PRESETS,
    URDF_DIR,
    Morphology,
    joint_names,
    render_urdf,
    write_urdf,
)

REPO = Path(__file__).resolve().parent.parent


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_committed_urdf_is_byte_identical_to_a_fresh_render(name):
    committed = (URDF_DIR / f"{name}.urdf").read_text()
    assert render_urdf(PRESETS[name]) == committed


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_check_urdf_accepts_every_preset(name):
    if shutil.which("check_urdf") is None:
        pytest.skip("check_urdf (liburdfdom-tools) is not installed")
    out = subprocess.run(["check_urdf", str(URDF_DIR / f"{name}.urdf")], capture_output=True,
                         text=True)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "Successfully Parsed XML" in out.stdout


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_pybullet_loads_exactly_the_18_revolute_joints(name):
    import pybullet as p

    c = p.connect(p.DIRECT)
    try:
        robot = p.loadURDF(str(URDF_DIR / f"{name}.urdf"), physicsClientId=c)
        info = [p.getJointInfo(robot, j, physicsClientId=c)
                for j in range(p.getNumJoints(robot, physicsClientId=c))]
        revolute = [i[1].decode() for i in info if i[2] == p.JOINT_REVOLUTE]
        assert revolute == joint_names()
        limits = {i[1].decode(): (i[8], i[9], i[10], i[11]) for i in info}
        lo, hi, effort, velocity = limits["leg0_femur"]
        assert lo < 0 < hi and effort > 0 and velocity > 0
    finally:
        p.disconnect(c)


def test_pytorch_kinematics_has_six_serial_chains_to_the_feet():
    chains = foot_chains(render_urdf(PRESETS["asymmetric"]))
    assert len(chains) == 6
    for i, chain in enumerate(chains):
        assert chain.get_joint_parameter_names() == [f"leg{i}_{j}" for j in
                                                      ("coxa", "femur", "tibia")]
        assert chain.dtype == torch.float64


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_fk_recovers_link_lengths_and_matches_closed_form(name):
    m = PRESETS[name]
    fk = leg_features(m)
    assert fk.shape == (6, 6)
    torch.testing.assert_close(fk[:, :3], m.lengths(), atol=1e-9, rtol=0)
    torch.testing.assert_close(fk, analytic_leg_features(m.lengths()), atol=1e-9, rtol=0)


def test_features_tell_robots_apart_and_level_the_body():
    normal = analytic_leg_features(PRESETS["normal"].lengths())
    tall = analytic_leg_features(PRESETS["tall"].lengths())
    assert (tall[:, 3] > normal[:, 3]).all() and (tall[:, 5] > normal[:, 5]).all()
    asym = analytic_leg_features(PRESETS["asymmetric"].lengths())
    # the long right legs splay so that every foot is at the short legs' depth
    torch.testing.assert_close(asym[:, 4], torch.full((6,), 0.1206, dtype=torch.float64))
    splay = nominal_posture(PRESETS["asymmetric"].lengths())[:, 2]
    assert (splay[:3] == 0).all() and torch.allclose(splay[3:], torch.tensor(
        math.acos(0.1206 / 0.24), dtype=torch.float64))


def test_analytic_features_script():
    with warnings.catch_warnings():
        # TorchScript is deprecated since torch 2.9 but is the robot's artifact format.
        warnings.simplefilter("ignore", DeprecationWarning)
        scripted = torch.jit.script(analytic_leg_features)
    x = PRESETS["tall_short_middle"].lengths()
    assert torch.equal(scripted(x), analytic_leg_features(x))


@pytest.mark.parametrize("link", ["coxa", "femur", "tibia"])
@pytest.mark.parametrize("bad", [-0.1, 0.0, 0.6, float("nan"), float("inf")])
def test_bad_length_names_link_and_leg(link, bad):
    lengths = {k: [0.05] * 6 for k in ("coxa", "femur", "tibia")}
    lengths[link][4] = bad
    with pytest.raises(ValueError, match=f"{link} of leg {LEG_NAMES[4]}"):
        Morphology("x", **lengths)


def test_wrong_count_and_unknown_preset():
    with pytest.raises(ValueError, match="robot.femur: expected 6 lengths"):
        Morphology("x", [0.05] * 6, [0.02] * 5, [0.1] * 6)
    with pytest.raises(ValueError, match="robot='huge' is not a preset"):
        Morphology.preset("huge")
    with pytest.raises(ValueError, match="robot.name"):
        Morphology("a b", [0.05] * 6, [0.02] * 6, [0.1] * 6)


def test_presets_have_the_papers_lengths():
    normal, tall = (0.05, 0.0191, 0.1206), (0.1, 0.03, 0.24)
    assert PRESETS["normal"].lengths()[0].tolist() == list(normal)
    assert PRESETS["tall"].lengths()[3].tolist() == list(tall)
    tsm = PRESETS["tall_short_middle"].lengths()
    assert tsm[1].tolist() == list(normal) and tsm[0].tolist() == list(tall)
    nlm = PRESETS["normal_long_middle"].lengths()
    assert nlm[4].tolist() == list(tall) and nlm[5].tolist() == list(normal)
    asym = PRESETS["asymmetric"].lengths()
    assert asym[:3].tolist() == [list(normal)] * 3 and asym[3:].tolist() == [list(tall)] * 3


def test_write_urdf_is_atomic_and_named(tmp_path):
    path = write_urdf(PRESETS["tall"], tmp_path)
    assert path == tmp_path / "tall.urdf" and path.read_text() == render_urdf(PRESETS["tall"])
    assert [p.name for p in tmp_path.iterdir()] == ["tall.urdf"]


def _run_script(*args, cwd=REPO):
    return subprocess.run([sys.executable, "-m", "dcgait.jobs.generate_urdf", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=120)


def test_generate_urdf_script_rejects_a_bad_tibia_and_writes_nothing(tmp_path):
    before = {p.name: p.stat().st_mtime_ns for p in URDF_DIR.iterdir()}
    out = _run_script("robot.name=badbot", "robot.tibia=[-0.1,0.12,0.12,0.12,0.12,0.12]",
                      f"hydra.run.dir={tmp_path}")
    assert out.returncode != 0
    lines = out.stderr.strip().splitlines()
    assert lines == ["error: robot.tibia of leg LF: -0.1 m is not a length in [0.005, 0.5] m"]
    assert "Traceback" not in out.stderr + out.stdout
    assert {p.name: p.stat().st_mtime_ns for p in URDF_DIR.iterdir()} == before


def test_generate_urdf_script_reports_features(tmp_path):
    out = _run_script("robot=tall", f"hydra.run.dir={tmp_path}")
    assert out.returncode == 0, out.stderr
    assert "tall.urdf" in out.stdout and "reach" in out.stdout and "0.3700" in out.stdout


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_nominal_posture_holds_under_gravity(name):
    """Held by position control on flat ground for 5 s: height within 10 %, no tipping."""
    from dcgait.sim import SimConfig, Terrain, World

    world = World(PRESETS[name], Terrain(), SimConfig())
    p, c = world.p, world.client
    try:
        nominal = nominal_posture(PRESETS[name].lengths()).reshape(18).tolist()
        for _ in range(48):  # 0.2 s to settle onto the ground from the drop height
            world.command(nominal)
            p.stepSimulation(physicsClientId=c)
        start = p.getBasePositionAndOrientation(world.robot, physicsClientId=c)[0][2]
        for _ in range(5 * 240):
            world.command(nominal)
            p.stepSimulation(physicsClientId=c)
            pos, orn = p.getBasePositionAndOrientation(world.robot, physicsClientId=c)
            assert abs(pos[2] - start) <= 0.1 * start
            roll, pitch, _ = p.getEulerFromQuaternion(orn)
            assert abs(roll) < 0.1 and abs(pitch) < 0.1
    finally:
        world.close()


# -- failed joints: the fault model and its URDF ------------------------------------------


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


# -- faults as field tests inflict them: missing legs, shortened links, unpowered joints ---


def test_new_fault_kinds_parse_round_trip_and_load_through_the_library(tmp_path):
    import json

    from dcgait.cpg import tripod_params
    from dcgait.library import BehaviorLibrary, Example

    robot = NORMAL.with_faults(["RF.tibia:short:0.5", "LM:missing", "LB.femur:passive",
                                {"leg": "RF", "joint": "tibia", "locked": 0.2}], "field")
    assert [str(f) for f in robot.faults] == ["LM:missing", "LB.femur:passive",
                                              "RF.tibia:locked:0.2", "RF.tibia:short:0.5"]
    assert [f.kind for f in robot.faults] == ["missing", "passive", "locked", "short"]
    assert robot.faults[0].to_dict() == {"leg": "LM", "missing": True}
    assert Morphology(**json.loads(json.dumps(robot.to_dict()))) == robot
    assert robot.missing_legs == (False, True, False, False, False, False)
    built = robot.built_lengths()
    assert built[1].tolist() == [0.05, 0.0, 0.0] and float(built[3, 2]) == 0.0603
    assert torch.equal(robot.lengths(), NORMAL.lengths())  # the controller's posture
    table = robot.actuation()
    assert table[1].abs().sum() == 0 and table[2, 1].tolist() == [0.0, 0.0]
    ex = Example("field_s0", "walk", {"obstacle_height": 0.0}, robot,
                 tuple(tripod_params().tolist()), 0.1)
    BehaviorLibrary([ex]).save(tmp_path / "lib.json")
    assert BehaviorLibrary.load(tmp_path / "lib.json")[0].morphology == robot


@pytest.mark.parametrize("fault,message", [
    ("LM:missing:1", "write <leg>.<joint>:locked:<rad>"),
    ("LM.femur:missing", "<leg>:missing"),
    ("LM.femur:passive:1", "<leg>.<joint>:passive"),
    ("LM.tibia:short", "<leg>.<link>:short:<factor>"),
    ("LM.tibia:short:1.5", "damage LM.tibia: short=1.5 is not a fraction in (0, 1)"),
    ("LM.tibia:short:0", "short=0.0 is not a fraction"),
    ("LM.femur:short:0.1", "damage LM.femur:short:0.1: leaves 0.00191 m of the femur"),
    ("XX:missing", "damage.leg='XX'"),
    ("LM.knee:passive", "damage.joint='knee' of leg LM"),
    ({"leg": "LM", "joint": "femur", "missing": True}, "missing=True is a fault of the whole"),
    ({"leg": "LM", "joint": "femur", "passive": "yes"}, "passive='yes' must be true or false"),
    ({"leg": "LM", "joint": "femur", "passive": True, "short": 0.5}, "give either"),
    ({"leg": "LM", "broken": True}, "is not a fault"),
])
def test_a_bad_new_fault_names_the_field_and_the_fix(fault, message):
    with pytest.raises(ValueError) as err:
        NORMAL.with_faults([fault])
    assert message in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize("faults,message", [
    (["LM:missing", "LM.femur:locked:0.1"], "leg LM is missing; drop its fault LM.femur"),
    (["LM:missing", "LM:missing"], "leg LM has more than one fault"),
    (["LM.tibia:short:0.5", "LM.tibia:short:0.7"], "LM.tibia has more than one fault"),
    (["LM.femur:passive", "LM.femur:torque:0.5"], "LM.femur has more than one fault"),
])
def test_faults_that_contradict_each_other_are_refused(faults, message):
    with pytest.raises(ValueError, match=message):
        NORMAL.with_faults(faults)


def test_the_urdf_removes_a_missing_leg_shortens_a_link_and_unpowers_a_joint():
    import xml.etree.ElementTree as ET

    robot = NORMAL.with_faults(["LM:missing", "RF.tibia:short:0.5", "LB.femur:passive"], "d")
    root = ET.fromstring(render_urdf(robot))
    links = {link.get("name") for link in root.iter("link")}
    assert "leg1_coxa_link" in links and not {n for n in links if n.startswith("leg1_")} - {
        "leg1_coxa_link"}
    joints = {j.get("name"): j for j in root.iter("joint")}
    assert joints["leg3_foot_joint"].find("origin").get("xyz") == "0 0 -0.0603"
    assert joints["leg2_femur"].find("limit").get("effort") == "0.0"
    assert joints["leg1_coxa"].find("limit").get("effort") == "0.0"  # the stump's motor
    chains = foot_chains(render_urdf(robot))
    assert chains[1] is None and all(c is not None for i, c in enumerate(chains) if i != 1)
    features = leg_features(robot)
    assert features[1].tolist() == [0.05, 0.0, 0.0, 0.0, 0.0, 0.0]
    assert float(features[3, 2]) == pytest.approx(0.0603, abs=1e-12)
    assert torch.allclose(features[0], leg_features(NORMAL)[0], atol=1e-12)


def test_the_field_damage_set_has_every_kind_on_both_robots():
    from dcgait.robot import damage_set

    robots = damage_set("field")
    names = [name for name, _ in robots]
    assert len(set(names)) == len(names)
    for base in ("normal", "tall"):
        mine = [r for name, r in robots if name.startswith(base + "_")]
        assert len(mine) >= 12 and all(r.intact.lengths().equal(PRESETS[base].lengths())
                                       for r in mine)
        kinds = [tuple(f.kind for f in r.faults) for r in mine]
        assert sum(k == ("missing",) for k in kinds) == 6
        assert sum(k == ("missing", "missing") for k in kinds) == 6
        assert {("short",), ("passive",), ("locked",)} <= set(kinds)


@pytest.mark.parametrize("source,message", [
    ("nope", "damage_set=nope: no such set; choose one of ['field']"),
    ({"robots": ["huge"], "conditions": [{"name": "x", "faults": ["LM:missing"]}]},
     "robots=['huge'] must list presets"),
    ({"robots": ["normal"], "conditions": [{"name": "x", "faults": ["LM:gone"]}]},
     "damage_set: conditions[0] (x): damage='LM:gone': write"),
    ({"robots": ["normal"], "conditions": [{"name": "x", "faults": []}]},
     "conditions[0] (x): faults must be a non-empty list"),
    ({"robots": ["normal"], "conditions": [{"name": "x", "faults": ["LM:missing"]}] * 2},
     "condition 'normal_x' appears more than once"),
    ({"robots": ["normal"]}, "expected the keys robots and conditions"),
])
def test_a_bad_damage_set_is_one_line_naming_the_entry(source, message):
    from dcgait.robot import damage_set

    with pytest.raises(ValueError) as err:
        damage_set(source)
    assert message in str(err.value) and "\n" not in str(err.value)
