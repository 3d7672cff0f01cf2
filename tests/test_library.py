"""Tests of dcgait.library: examples, the behavior library file and its validation."""

from __future__ import annotations

import json

import pytest
from conftest import NORMAL

from dcgait.cpg import tripod_params
from dcgait.library import (
    DEFAULT_LIBRARY,
    BehaviorLibrary,
    Example,
    LibraryError,
    example_id,
)
from dcgait.robot import PRESETS


def _example(**overrides) -> Example:
    fields = dict(id="normal_h0.010_s0", behavior="walk", terrain={"obstacle_height": 0.01},
                  morphology=PRESETS["normal"], params=tuple(tripod_params().tolist()),
                  reward=0.42, ga={"population": 50}, seed=0,
                  provenance={"git_revision": "abc"})
    fields.update(overrides)
    return Example(**fields)


def test_round_trip(tmp_path):
    lib = BehaviorLibrary([_example(), _example(id="tall_h0.000_s1", morphology=PRESETS["tall"],
                                                terrain={"obstacle_height": 0.0}, seed=1)],
                          provenance={"config": {"x": 1}})
    path = lib.save(tmp_path / "lib.json")
    back = BehaviorLibrary.load(path)
    assert back == lib
    assert back["tall_h0.000_s1"].morphology == PRESETS["tall"]
    assert [e.id for e in back.select(robot="normal", obstacle_height=0.01)] == ["normal_h0.010_s0"]
    assert [p.name for p in tmp_path.iterdir()] == ["lib.json"]  # no temp file left


def test_add_replaces_same_id():
    lib = BehaviorLibrary([_example()])
    lib.add(_example(reward=1.0))
    assert len(lib) == 1 and lib[0].reward == 1.0


def test_example_id():
    assert example_id("normal", 0.03, 1) == "normal_h0.030_s1"


def _corrupt(tmp_path, mutate):
    doc = BehaviorLibrary([_example()]).to_dict()
    mutate(doc)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(doc))
    return path


@pytest.mark.parametrize("mutate,match", [
    (lambda d: d["examples"][0]["params"].__setitem__(9, 7.0),
     r"examples\[0\] \(normal_h0.010_s0\).params\[9\] \(b1\): 7.0 is not a number in \[0.0, 2.5\]"),
    (lambda d: d["examples"][0]["params"].pop(), r"params: expected a list of 48 numbers"),
    (lambda d: d["examples"][0]["params"].__setitem__(0, "x"), r"params\[0\] \(a0\)"),
    (lambda d: d["examples"][0]["morphology"]["tibia"].__setitem__(2, -0.1),
     r"morphology: robot.tibia of leg LB"),
    (lambda d: d["examples"][0]["terrain"].__setitem__("obstacle_height", 0.5),
     r"terrain.obstacle_height"),
    (lambda d: d["examples"][0].__setitem__("behavior", "dance"), r"behavior: 'dance'"),
    (lambda d: d["examples"][0].__setitem__("colour", "red"), r"unknown field\(s\) \['colour'\]"),
    (lambda d: d["examples"][0].pop("reward"), r"missing field\(s\) \['reward'\]"),
    (lambda d: d["examples"][0].__setitem__("reward", float("nan")), r"reward: expected a finite"),
    (lambda d: d["examples"][0].__setitem__("seed", 1.5), r"seed: expected an integer"),
    (lambda d: d["examples"].append(dict(d["examples"][0])), r"duplicate example id"),
    (lambda d: d.__setitem__("version", 99), r"version 99 is not supported"),
    (lambda d: d.__setitem__("format", "other"), r"not a dcgait behavior library"),
])
def test_every_validation_error_names_entry_and_field(tmp_path, mutate, match):
    with pytest.raises(LibraryError, match=match) as info:
        BehaviorLibrary.load(_corrupt(tmp_path, mutate))
    assert "\n" not in str(info.value)


def test_unreadable_and_missing_files(tmp_path):
    bad = tmp_path / "truncated.json"
    bad.write_text('{"format": "dcgait.behavior_library", "exam')
    with pytest.raises(LibraryError, match="not valid JSON"):
        BehaviorLibrary.load(bad)
    with pytest.raises(LibraryError, match="no such file.*dcgait build-library"):
        BehaviorLibrary.load(tmp_path / "nope.json")


def test_shipped_library_is_valid_and_has_the_papers_composition():
    if not DEFAULT_LIBRARY.exists():
        pytest.skip("the shipped library has not been built yet")
    lib = BehaviorLibrary.load()
    counts = {}
    for ex in lib:
        counts[ex.morphology.name] = counts.get(ex.morphology.name, 0) + 1
        assert ex.ga["population"] >= 50 and ex.ga["generations"] >= 10
        assert ex.provenance["git_revision"]
    assert counts == {"normal": 13, "tall": 7, "tall_short_middle": 5,
                      "normal_long_middle": 1, "asymmetric": 1}
    assert {ex.obstacle_height for ex in lib} == {0.0, 0.01, 0.02, 0.03, 0.04, 0.05}


# -- entries of damaged robots ------------------------------------------------------------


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
