"""A map's gaits measured on damaged robots (real PyBullet), and the damage prior learned
from them: held-out damages predicted from the others, never from their own rollouts."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from dcgait.adapt import (
    Adaptation,
    DamagePrior,
    DamageRollouts,
    GaitMap,
    choose_gaits,
    load_damage_rollouts,
    measure_damage,
    mirror_condition,
)
from dcgait.evaluators import SerialEvaluator
from dcgait.library import DEFAULT_LIBRARY, BehaviorLibrary
from dcgait.robot import LEG_NAMES as LEGS
from dcgait.robot import damage_set
from dcgait.sim import SimConfig, Terrain


def test_mirror_condition_swaps_the_sides():
    assert mirror_condition("LF_RB_missing") == "RF_LB_missing"
    assert mirror_condition("RM_tibia_short") == "LM_tibia_short"
    assert mirror_condition("LB_femur_passive") == "RB_femur_passive"
    assert mirror_condition(mirror_condition("LM_LB_missing")) == "LM_LB_missing"


def _map(n: int, seed: int = 0) -> GaitMap:
    library = BehaviorLibrary.load(DEFAULT_LIBRARY)
    base = torch.stack([ex.params_tensor() for ex in library]).to(torch.float64)
    g = torch.Generator().manual_seed(seed)
    params = base[torch.randint(len(base), (n,), generator=g)]
    return GaitMap(params, torch.rand(n, 6, generator=g, dtype=torch.float64),
                   torch.rand(n, generator=g, dtype=torch.float64))


def test_choose_gaits_takes_the_best_and_the_light_footed():
    gait_map = _map(40)
    chosen = choose_gaits(gait_map, best=5, per_leg=2).tolist()
    best = torch.argsort(gait_map.rewards, descending=True)[:5].tolist()
    assert set(best) <= set(chosen) and chosen == sorted(chosen)
    better = torch.argsort(gait_map.rewards, descending=True)[:20]
    for leg in range(6):
        lightest = better[gait_map.descriptors[better, leg].argmin()]
        assert int(lightest) in chosen
    assert len(chosen) <= 5 + 6 * 2


def test_measure_damage_on_pybullet_resumes_and_refuses_other_seeds(tmp_path):
    gait_map = _map(3)
    robots = [(name.split("_", 1)[1], robot) for name, robot in damage_set("field")
              if name in ("normal_LM_missing", "normal_RM_tibia_short")]
    gaits = torch.tensor([0, 2])
    out = tmp_path / "damage.npz"
    with SerialEvaluator(SimConfig(duration=0.5, startup=0.1, settle=0.05)) as ev:
        data = measure_damage(ev, gait_map, robots, Terrain(), gaits, lambda k: [5 + k], out,
                              {"test": True}, log=lambda line: None)
        assert data.conditions == ("LM_missing", "RM_tibia_short")
        assert data.rewards.shape == (2, 2) and data.descriptors.shape == (2, 2, 6)
        assert data.missing.tolist() == [[False, True, False, False, False, False],
                                         [False] * 6]
        # the missing leg never touches the ground
        assert bool((data.descriptors[0, :, 1] == 0).all())
        back = load_damage_rollouts(out)
        assert torch.equal(back.rewards, data.rewards) and back.provenance["test"] is True
        # a finished file is continued without a rollout; other seeds are refused
        again = measure_damage(ev, gait_map, robots, Terrain(), gaits, lambda k: [5 + k], out,
                               log=lambda line: pytest.fail("no condition is redone"))
        assert torch.equal(again.rewards, data.rewards)
        with pytest.raises(ValueError, match="other gaits or seeds"):
            measure_damage(ev, gait_map, robots, Terrain(), gaits, lambda k: [9], out)
    back.check_map(gait_map)
    with pytest.raises(ValueError, match="measured on another map"):
        back.check_map(_map(3, seed=1))
    (tmp_path / "bad.npz").write_bytes(b"not an archive")
    with pytest.raises(ValueError, match=r"damage rollouts .*bad.npz: not readable"):
        load_damage_rollouts(tmp_path / "bad.npz")
    with pytest.raises(FileNotFoundError, match="dcgait damage-rollouts"):
        load_damage_rollouts(tmp_path / "none.npz")


def synthetic_rollouts(gait_map: GaitMap, noise: float = 0.05, seed: int = 0,
                       ) -> DamageRollouts:
    """Every single leg lost, in turn: a gait earns its intact reward less twice its duty
    factor on the lost leg (a gait that stood on it falls without it), plus noise."""
    n = len(gait_map)
    g = torch.Generator().manual_seed(seed)
    missing = torch.eye(6, dtype=torch.bool)
    rewards = torch.stack([gait_map.rewards - 2 * gait_map.descriptors[:, leg]
                           for leg in range(6)])
    rewards = rewards + noise * torch.randn(rewards.shape, generator=g, dtype=torch.float64)
    return DamageRollouts("normal", tuple(f"{leg}_missing" for leg in LEGS), missing,
                          torch.arange(n), gait_map.params, rewards,
                          gait_map.descriptors.expand(6, n, 6).clone())


def test_the_damage_prior_predicts_a_held_out_damage_from_the_others():
    from scipy.stats import spearmanr

    gait_map = _map(60)
    data = synthetic_rollouts(gait_map)
    held = ("LB_missing", "RB_missing")
    lost = (False, False, True, False, False, False)
    prior = DamagePrior(gait_map, data, lost, exclude=held)
    c = prior.candidates()
    truth = gait_map.rewards - 2 * gait_map.descriptors[:, 2]
    assert spearmanr(c.mean.numpy(), truth.numpy()).statistic > 0.8
    assert bool((c.sd > 0).all()) and c.features.shape == (60, 6)
    first = Adaptation(prior).ask()
    assert first.source == "damage"
    assert float(truth[int(first.label.split()[-1])]) >= float(truth.quantile(0.75))

    # the held-out damages' own rollouts are never read: changing them changes nothing
    other = DamageRollouts(data.preset, data.conditions, data.missing, data.gaits, data.params,
                           data.rewards.clone(), data.descriptors)
    other.rewards[2] = torch.from_numpy(np.random.default_rng(0).normal(size=60))
    other.rewards[5] = 5.0
    assert torch.equal(DamagePrior(gait_map, other, lost, exclude=held).candidates().mean,
                       c.mean)
    with pytest.raises(ValueError, match="1 damages left to learn from"):
        DamagePrior(gait_map, data, lost, exclude=data.conditions[1:])


@pytest.mark.parametrize("override, message", [
    ("preset=wide", "error: preset=wide: not a robot of damage set field"),
    ("rollouts=0", "error: rollouts=0: need a whole number >= 1"),
    ("map=/nonexistent.npz", "error: map /nonexistent.npz: no such file"),
])
def test_the_job_refuses_bad_settings_in_one_line(tmp_path, override, message):
    from conftest import FAST, run

    done = run("damage_rollouts.py", override, f"path={tmp_path}/d.npz", *FAST, cwd=tmp_path)
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [message]
    assert not (tmp_path / "d.npz").exists()
