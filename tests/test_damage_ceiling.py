"""The damage ceiling: the repertoire's best gait for a damaged robot, on real rollouts."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from dcgait.evaluators import SerialEvaluator
from dcgait.repertoire import Repertoire
from dcgait.robot import PRESETS
from dcgait.sim import Terrain
from dcgait.studies.damage_ceiling import (
    CeilingConfig,
    candidates,
    ceiling_markdown,
    damage_ceiling,
)

TINY = CeilingConfig(candidates=4, screen_rollouts=1, choose_from=2, choice_rollouts=1,
                     fresh_rollouts=3)


@pytest.fixture(scope="module")
def rep() -> Repertoire:
    return Repertoire.shipped("normal")


def test_a_missing_legs_candidates_include_the_elites_that_lean_least_on_it(rep):
    robot = PRESETS["normal"].with_faults(["LB:missing"], "normal_LB_missing")
    cfg = CeilingConfig(candidates=20, unloaded_share=0.5)
    chosen = candidates(rep, robot, cfg)
    assert len(chosen) == len(set(chosen.tolist())) == 20
    load = rep.descriptors[:, 2]
    # half of them: the 10 lowest LB duty factors of the whole map
    assert set(torch.argsort(load, stable=True)[:10].tolist()) <= set(chosen.tolist())
    # the rest by build reward; an intact-joint fault takes them all by reward
    assert set(rep.best(5).tolist()) <= set(chosen.tolist())
    locked = PRESETS["normal"].with_faults(["RF.femur:locked:0.0"])
    assert candidates(rep, locked, cfg).tolist() == rep.best(20).tolist()


def test_the_ceiling_judges_the_chosen_elite_beside_the_pre_damage_gait_and_resumes(
        rep, tmp_path):
    conditions = [(n, PRESETS["normal"].with_faults(f, n)) for n, f in
                  [("normal_RM_missing", ["RM:missing"]),
                   ("normal_LB_femur_passive", ["LB.femur:passive"])]]
    pre = rep.params[int(rep.best(1))]
    checkpoint = tmp_path / "ceiling.json"
    records = damage_ceiling(rep, pre, 0.5, conditions, SerialEvaluator(), Terrain(), TINY,
                             checkpoint, progress=False)
    assert [r["condition"] for r in records] == ["normal_RM_missing", "normal_LB_femur_passive"]
    for r in records:
        assert len(r["fresh"]) == len(r["pre_damage_fresh"]) == 3
        assert r["recovered"] == pytest.approx(np.median(r["fresh"]) / 0.5)
        assert r["pre_damage_recovered"] == pytest.approx(np.median(r["pre_damage_fresh"]) / 0.5)
        assert r["gain"]["mean"] == pytest.approx(np.mean(np.subtract(r["fresh"],
                                                                      r["pre_damage_fresh"])))
        assert r["rollouts"] == 4 + 2 + 6
    # a missing leg's duty factor is 0 on whichever gait
    assert records[0]["duty_factors"][4] == 0.0 == records[0]["pre_damage_duty_factors"][4]
    assert records[0]["kind"] == "single leg" and records[1]["kind"] == "other"
    # resuming rolls nothing out (no evaluator at all) and gives the same records
    again = damage_ceiling(rep, pre, 0.5, conditions, None, Terrain(), TINY, checkpoint,
                           progress=False)
    assert again == records
    # settings that differ from the checkpoint's are refused, not mixed in
    with pytest.raises(ValueError, match="other settings"):
        damage_ceiling(rep, pre, 0.5, conditions, None, Terrain(),
                       CeilingConfig(candidates=5, choose_from=2), checkpoint, progress=False)
    broken = tmp_path / "broken.json"
    broken.write_text("{")
    with pytest.raises(ValueError, match="not a damage-ceiling checkpoint"):
        damage_ceiling(rep, pre, 0.5, conditions, None, Terrain(), TINY, broken,
                       progress=False)
    text = ceiling_markdown(records, 0.5, "elite 0", TINY)
    assert "| normal_RM_missing | single leg |" in text and "single leg (1)" in text
    assert json.loads(checkpoint.read_text())["key"]["robot"] == "normal"


@pytest.mark.parametrize("field, value, match", [
    ("candidates", 0, r"damage.candidates=0: expected an integer >= 1"),
    ("unloaded_share", 1.5, r"damage.unloaded_share=1.5: expected a fraction"),
    ("choose_from", 300, r"damage.choose_from=300: expected at most damage.candidates"),
])
def test_a_bad_ceiling_setting_is_one_line_naming_it(field, value, match):
    with pytest.raises(ValueError, match=match):
        CeilingConfig(**{field: value})


def test_a_pre_damage_gait_that_does_not_walk_has_no_fraction(rep):
    with pytest.raises(ValueError, match="not positive"):
        damage_ceiling(rep, rep.params[0], -0.1, [], None, Terrain(), TINY, progress=False)
