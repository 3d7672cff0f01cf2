"""Tests of dcgait.features: discretization, feature groups, context encoding, labelling."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch
import yaml
from conftest import NORMAL, ROOT, SMALL, SMALL_DAMAGE, synthetic_library
from hypothesis import given, settings
from hypothesis import strategies as st

from dcgait.cpg import PARAM_RANGES, param_kinds
from dcgait.features import Discretization, FeatureSpec
from dcgait.kinematics import analytic_leg_features
from dcgait.library import Example
from dcgait.robot import PRESETS
from dcgait.training import LabelledSet

CONF = Path(__file__).resolve().parent.parent / "dcgait" / "conf" / "features"


def load_spec(name: str) -> FeatureSpec:
    return FeatureSpec.from_dict(yaml.safe_load((CONF / f"{name}.yaml").read_text()))


@pytest.fixture(scope="module")
def paper() -> FeatureSpec:
    return load_spec("paper")


# -- discretization -------------------------------------------------------------------------


def test_discretization_levels_span_the_paper_ranges():
    d = Discretization()
    assert d.values.shape == (48, 21)
    ranges = list(PARAM_RANGES.values())
    for p, kind in enumerate(param_kinds()):
        expected = torch.linspace(*ranges[kind], 21, dtype=torch.float64)
        assert torch.equal(d.values[p], expected)


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(-1.0, 1.0), min_size=48, max_size=48))
def test_to_levels_is_the_nearest_level(unit):
    d = Discretization()
    lo, hi = d.values[:, 0], d.values[:, -1]
    params = lo + (hi - lo) * (torch.tensor(unit, dtype=torch.float64) + 1) / 2
    levels = d.to_levels(params)
    distance = (params.unsqueeze(-1) - d.values).abs()
    chosen = distance.gather(-1, levels.unsqueeze(-1)).squeeze(-1)
    assert torch.all(chosen <= distance.min(dim=-1).values)


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_to_values_and_back(dtype):
    d = Discretization().to(dtype)
    assert d.values.dtype == dtype
    levels = torch.randint(0, 21, (5, 48), generator=torch.Generator().manual_seed(0))
    values = d.to_values(levels)
    assert values.shape == (5, 48) and values.dtype == dtype
    assert torch.equal(d.to_levels(values), levels)


def test_discretization_errors_and_dict_round_trip():
    d = Discretization(11)
    assert Discretization.from_dict(d.to_dict()).levels == 11
    with pytest.raises(ValueError, match="ranges"):
        Discretization.from_dict({"levels": 21, "ranges": {"a": [0, 1], "b": [0, 2.5],
                                                           "k": [-3.5, 3.5]}})
    with pytest.raises(ValueError, match="levels"):
        Discretization(1)
    with pytest.raises(ValueError, match="48"):
        d.to_levels(torch.zeros(47))
    with pytest.raises(ValueError, match="finite"):
        d.to_levels(torch.full((48,), float("nan")))
    with pytest.raises(ValueError, match=r"\[0, 10\]"):
        d.to_values(torch.full((48,), 11))


# -- feature spec ---------------------------------------------------------------------------


def test_paper_spec_reproduces_the_paper_counts(paper):
    assert paper.counts == (2, 180, 48, 132)
    assert paper.num_weights == 2_280_960
    for group in ("correspondence", "value", "parameter", "context"):
        names = [f.name for f in paper.features[group]]
        assert len(set(names)) == len(names)
        assert all(f.description for f in paper.features[group])
    assert len(paper.describe().splitlines()) == 1 + 4 + 2 + 180 + 48 + 132


def test_small_spec_is_smaller(paper):
    small = load_spec("small")
    assert small.num_weights < paper.num_weights / 10
    assert small != paper


def test_value_features_are_kind_specific_tests_of_the_level(paper):
    table = paper.value_features()
    assert table.shape == (48, 21, 180)
    kinds = paper.value_feature_kinds()
    for p, kind in enumerate(param_kinds()):
        for level in range(21):
            active = {paper.features["value"][v].name for v in table[p, level].nonzero()[:, 0]}
            k = "abk"[kind]
            expected = ({f"{k}: level == {level}"}
                        | {f"{k}: level >= {t}" for t in range(1, level + 1)}
                        | {f"{k}: |level - {t}| <= 1" for t in range(1, 20)
                           if abs(level - t) <= 1})
            assert active == expected
            assert all(kinds[v] == k for v in table[p, level].nonzero()[:, 0])


def test_context_features_follow_their_definitions(paper):
    names = [f.name for f in paper.features["context"]]
    for morphology in PRESETS.values():
        for height in (0.0, 0.01, 0.03, 0.055, 0.1):
            x = paper.context_features(morphology, height, "walk")
            legs = analytic_leg_features(morphology.lengths())
            expected = []
            for name in names:
                if name == "behavior=walk":
                    expected.append(True)
                elif name.startswith("obstacle_height>="):
                    expected.append(height >= float(name.split(">=")[1]) - 1e-12)
                else:
                    leg, rest = name.split(".", 1)
                    column, t = rest.split(">=")
                    i = ("LF", "LM", "LB", "RF", "RM", "RB").index(leg)
                    j = ("coxa", "femur", "tibia", "reach", "depth", "extent").index(column)
                    expected.append(bool(legs[i, j] >= float(t)))
            assert x.tolist() == [float(e) for e in expected], (morphology.name, height)


def test_thresholds_meet_values_written_differently(paper):
    # 0.01 m reaches the 0.010 threshold however it was computed or rounded.
    ref = paper.context_features(PRESETS["normal"], 0.01, "walk")
    for height in (0.1 * 0.1, torch.tensor(0.01, dtype=torch.float32)):
        assert torch.equal(paper.context_features(PRESETS["normal"], height, "walk"), ref)
    assert ref[2] == 1 and ref[3] == 0


@pytest.mark.parametrize(
    ("args", "message"),
    [
        ((PRESETS["normal"], -0.01, "walk"),
         r"^context: obstacle_height=-0\.01 is outside \[0, 0\.1\] m$"),
        ((PRESETS["normal"], 0.2, "walk"), r"^context: obstacle_height=0\.2 is outside"),
        ((PRESETS["normal"], float("nan"), "walk"), r"^context: obstacle_height=nan"),
        ((PRESETS["normal"], "high", "walk"), r"^context: obstacle_height='high' is not a"),
        ((PRESETS["normal"], 0.01, "run"), r"^context: behavior='run' is not one of"),
        ((torch.full((5, 3), 0.1), 0.01, "walk"), r"^context: lengths have shape \(5, 3\)"),
        ((torch.full((6, 3), 0.9), 0.01, "walk"),
         r"^context: lengths\[0, 0\] \(LF coxa\)=0\.9 is outside \[0\.005, 0\.5\] m$"),
        ((torch.full((6, 3), 0.0), 0.01, "walk"), r"^context: lengths\[0, 0\]"),
    ],
)
def test_context_outside_the_domain_is_one_line_error(paper, args, message):
    with pytest.raises(ValueError, match=message) as info:
        paper.context_features(*args)
    assert "\n" not in str(info.value)


def test_lengths_tensor_equals_morphology(paper):
    m = PRESETS["asymmetric"]
    assert torch.equal(paper.context_features(m.lengths(), 0.02, "walk"),
                       paper.context_features(m, 0.02, "walk"))


@pytest.mark.filterwarnings("ignore:`torch.jit.script` is deprecated")
@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_context_encoder_scripts_and_matches_eager(paper, dtype):
    encoder = paper.encoder()
    scripted = torch.jit.script(encoder)
    g = torch.Generator().manual_seed(0)
    lengths = (0.05 + 0.2 * torch.rand(16, 6, 3, generator=g)).to(dtype)
    height = (0.06 * torch.rand(16, generator=g)).to(dtype)
    behavior = torch.zeros(16, dtype=torch.long)
    eager = encoder(lengths, height, behavior)
    assert eager.shape == (16, 132) and eager.dtype == dtype
    assert torch.equal(scripted(lengths, height, behavior), eager)
    assert set(eager.unique().tolist()) <= {0.0, 1.0}


def test_spec_dict_round_trip_and_equality(paper):
    again = FeatureSpec.from_dict(paper.to_dict())
    assert again == paper and hash(again) == hash(paper)
    changed = paper.to_dict()
    changed["context"]["obstacle_height"] = changed["context"]["obstacle_height"][:-1]
    assert FeatureSpec.from_dict(changed) != paper


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda c: c.update(extra=1), r"^features: expected keys"),
        (lambda c: c["value"].update(equal=[0, 21]), r"^features\.value\.equal: 21 is not a"),
        (lambda c: c["value"].update(sometimes=[1]), r"unknown test"),
        (lambda c: c["context"].update(behaviors=["run"]), r"behaviors"),
        (lambda c: c["context"]["leg"].update(knee=[0.1]), r"features\.context\.leg"),
        (lambda c: c["context"].update(obstacle_height=["x"]), r"obstacle_height: 'x'"),
    ],
)
def test_bad_feature_config_is_one_line_error(paper, edit, message):
    config = paper.to_dict()
    edit(config)
    with pytest.raises(ValueError, match=message):
        FeatureSpec.from_dict(config)


# -- labelled set ---------------------------------------------------------------------------


def distinct_library(n: int):
    """``n`` examples with distinct contexts: one robot per example, same height."""
    from conftest import random_robots

    return synthetic_library(n, seed=0, robots=tuple(random_robots(n, seed=7)))


def test_labelled_set_of_27_examples_has_27216_rows(paper):
    library = distinct_library(27)
    data = LabelledSet.from_library(library, paper, Discretization())
    assert len(data) == 27 * 48 * 21 == 27_216
    assert data.contexts.shape == (27, 132)
    assert torch.equal(data.example_weight, torch.ones(27, dtype=torch.float64))
    labels = torch.zeros(27, 48, 21, dtype=torch.long)
    group = torch.arange(len(data)) // (48 * 21)
    labels[group, data.parameter, data.level] = data.label
    assert torch.equal(labels.sum(-1), torch.ones(27, 48, dtype=torch.long))
    assert torch.equal(labels.argmax(-1), data.example_levels)
    # The true level is the nearest one to each example's parameters.
    levels = Discretization().to_levels(torch.stack([ex.params_tensor() for ex in library]))
    order = [next(i for i, ex in enumerate(library) if ex.id == ids[0])
             for ids in data.example_ids]
    assert torch.equal(data.example_levels, levels[order])
    assert torch.all(data.context[1:] >= data.context[:-1])


def test_duplicate_examples_are_merged_with_a_weight(paper):
    ex = distinct_library(2).examples
    twin = Example(ex[0].id + "_twin", ex[0].behavior, ex[0].terrain, ex[0].morphology,
                   ex[0].params, ex[0].reward)
    # Same context, other levels: a separate example sharing the context.
    other = Example("other", ex[0].behavior, ex[0].terrain, ex[0].morphology,
                    ex[1].params, ex[1].reward)
    data = LabelledSet.from_library([ex[0], ex[1], twin, other], paper, Discretization())
    assert data.contexts.shape[0] == 2
    assert sorted(data.example_weight.tolist()) == [1.0, 1.0, 2.0]
    assert (ex[0].id, twin.id) in data.example_ids
    assert len(data) == 3 * 48 * 21
    assert data.weight.sum() == 4 * 48 * 21


def test_example_weights_add_up_where_examples_merge(paper):
    ex = distinct_library(2).examples
    twin = Example(ex[0].id + "_twin", ex[0].behavior, ex[0].terrain, ex[0].morphology,
                   ex[0].params, ex[0].reward)
    data = LabelledSet.from_library([ex[0], ex[1], twin], paper, Discretization(),
                                    weights=[4.0, 1.0, 0.5])
    weights = dict(zip(data.example_ids, data.example_weight.tolist()))
    assert weights == {(ex[0].id, twin.id): 4.5, (ex[1].id,): 1.0}
    assert data.weight.sum() == 5.5 * 48 * 21
    for bad in ([1.0, 1.0], [1.0, 0.0, 1.0], [1.0, float("nan"), 1.0]):
        with pytest.raises(ValueError, match="expected 3 positive example weights"):
            LabelledSet.from_library([ex[0], ex[1], twin], paper, Discretization(), bad)


def test_labelled_set_errors(paper):
    with pytest.raises(ValueError, match="no examples"):
        LabelledSet.from_library([], paper, Discretization())
    with pytest.raises(ValueError, match="11 levels"):
        LabelledSet.from_library(distinct_library(1), paper, Discretization(11))
    ex = distinct_library(1)[0]
    tall = Example("h", "walk", {"obstacle_height": 0.2}, ex.morphology, ex.params, 0.0)
    with pytest.raises(ValueError, match=r"example h: context: obstacle_height=0\.2"):
        LabelledSet.from_library([tall], paper, Discretization())


# -- damage features ----------------------------------------------------------------------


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
    expanded = yaml.safe_load((ROOT / "dcgait/conf/features/expanded.yaml").read_text())
    assert FeatureSpec(expanded).counts == (2, 180, 48, 366)
    with pytest.raises(ValueError, match="features.context.damage: expected a mapping"):
        FeatureSpec({**SMALL, "context": {**SMALL["context"], "damage": {"angle": [0.1]}}})
    with pytest.raises(ValueError, match="features.context.damage.torque: 'x' is not"):
        FeatureSpec({**SMALL, "context": {**SMALL["context"], "damage": {"torque": ["x"]}}})
