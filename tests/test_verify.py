"""Two-round verification (dcgait.verify.screen) on the real PyBullet rollouts."""

from __future__ import annotations

import pytest
import torch

from dcgait.cpg import tripod_params
from dcgait.evaluators import make_evaluator
from dcgait.ga import random_params
from dcgait.robot import PRESETS
from dcgait.sim import SimConfig, Terrain
from dcgait.verify import median_reward, screen, verify

SCREEN, CONFIRM = [11], [12, 13]


@pytest.fixture(scope="module")
def evaluator():
    with make_evaluator("serial", SimConfig(duration=0.5, startup=0.0, settle=0.05)) as ev:
        yield ev


@pytest.fixture(scope="module")
def candidates():
    draws = random_params(4, torch.Generator().manual_seed(3), symmetric=True)
    return torch.cat([tripod_params().double()[None], draws.double()])


def test_the_kept_candidate_survived_screening_and_is_judged_on_every_rollout(evaluator,
                                                                              candidates):
    robot, world = PRESETS["normal"], Terrain()
    results, best = screen(candidates, robot, world, evaluator, SCREEN, CONFIRM, keep=2)
    screened = [median_reward(rs[:1]) for rs in results]
    finalists = sorted(range(5), key=lambda i: -screened[i])[:2]
    assert best in finalists
    assert [len(rs) for rs in results] == [3 if i in finalists else 1 for i in range(5)]
    assert [r.seed for r in results[best]] == SCREEN + CONFIRM
    # the kept one has the best median over all of its rollouts among the finalists
    assert median_reward(results[best]) == max(median_reward(results[i]) for i in finalists)
    # the same rollouts as one round of the paper's verification on those seeds
    again, _ = verify(candidates[best:best + 1], robot, world, evaluator, SCREEN + CONFIRM)
    assert [r.reward for r in again[0]] == [r.reward for r in results[best]]


def test_an_incumbent_goes_on_and_is_replaced_only_on_the_confirmation(evaluator, candidates):
    robot, world = PRESETS["normal"], Terrain()
    plain, _ = screen(candidates, robot, world, evaluator, SCREEN, CONFIRM, keep=2)
    worst = min(range(5), key=lambda i: (median_reward(plain[i][:1]), -i))
    results, best = screen(candidates, robot, world, evaluator, SCREEN, CONFIRM, keep=2,
                           incumbent=worst)
    finalists = [i for i, rs in enumerate(results) if len(rs) == 3]
    screened = [median_reward(rs[:1]) for rs in plain]
    challenger = max((i for i in range(5) if i != worst), key=lambda i: (screened[i], -i))
    assert finalists == sorted([worst, challenger]) and best in finalists
    confirmed = {i: median_reward(results[i][1:]) for i in finalists}
    assert best == (challenger if confirmed[challenger] > confirmed[worst] else worst)
    with pytest.raises(ValueError, match="incumbent=5: need a candidate index in"):
        screen(candidates, robot, world, evaluator, SCREEN, CONFIRM, keep=2, incumbent=5)
    with pytest.raises(ValueError, match="incumbent without confirm_seeds"):
        screen(candidates, robot, world, evaluator, SCREEN, [], keep=2, incumbent=0)


def test_a_paired_challenge_needs_a_one_sided_wilcoxon_win_on_the_same_seeds(evaluator,
                                                                             candidates):
    from scipy.stats import wilcoxon

    robot, world, confirm = PRESETS["normal"], Terrain(), list(range(20, 28))
    # with two confirmation rollouts no paired test reaches 0.05: the incumbent stays
    _, best = screen(candidates, robot, world, evaluator, SCREEN, CONFIRM, keep=3,
                     incumbent=4, paired=True)
    assert best == 4
    results, best = screen(candidates, robot, world, evaluator, SCREEN, confirm, keep=3,
                           incumbent=4, paired=True)
    finalists = [i for i, rs in enumerate(results) if len(rs) == 1 + len(confirm)]

    def wins(i):
        d = [a.reward - b.reward for a, b in zip(results[i][1:], results[4][1:])]
        return any(d) and wilcoxon(d, alternative="greater").pvalue < 0.05

    allowed = [4, *[i for i in finalists if i != 4 and wins(i)]]
    assert best == max(allowed, key=lambda i: (median_reward(results[i][1:]),
                                               -allowed.index(i)))


def test_screening_without_confirmation_is_one_round(evaluator, candidates):
    robot, world = PRESETS["tall"], Terrain(obstacle_height=0.02)
    results, best = screen(candidates, robot, world, evaluator, SCREEN, [], keep=5)
    plain, plain_best = verify(candidates, robot, world, evaluator, SCREEN)
    assert best == plain_best
    assert [[r.reward for r in rs] for rs in results] == [[r.reward for r in rs]
                                                          for rs in plain]


@pytest.mark.parametrize("keep,confirm,message", [
    (0, CONFIRM, "keep=0: need an integer in [1, 5]"),
    (6, CONFIRM, "keep=6: need an integer in [1, 5]"),
    (2, [11, 12], "screen_seeds and confirm_seeds overlap"),
])
def test_screen_rejects_bad_input_in_one_line(evaluator, candidates, keep, confirm, message):
    with pytest.raises(ValueError, match=message.replace("[", r"\[").replace("]", r"\]")):
        screen(candidates, PRESETS["normal"], Terrain(), evaluator, SCREEN, confirm, keep)


def test_screen_needs_a_screening_rollout(evaluator, candidates):
    with pytest.raises(ValueError, match="screen_seeds is empty"):
        screen(candidates, PRESETS["normal"], Terrain(), evaluator, [], CONFIRM, 2)
