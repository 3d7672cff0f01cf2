from __future__ import annotations

import pytest
import torch

from dcgait.robot import PRESETS
from dcgait.studies.ceiling import choose_transfer, transfer_choices, transfer_method
from dcgait.transfer import CrossEvaluation, context_vector

NORMAL, TALL = PRESETS["normal"], PRESETS["tall"]


def _cross() -> CrossEvaluation:
    # three gaits in four contexts: normal at 0 and 0.02 m, tall at 0 and 0.02 m
    rewards = torch.tensor([[0.9, 0.1, 0.0, 0.0],
                            [0.2, 0.7, 0.1, 0.9],
                            [0.5, 0.5, 0.8, 0.2]], dtype=torch.float64)
    return CrossEvaluation((NORMAL, NORMAL, TALL, TALL),
                           torch.tensor([0.0, 0.02, 0.0, 0.02], dtype=torch.float64), rewards)


def test_context_vector_is_the_links_then_the_height():
    v = context_vector(TALL, 0.03)
    assert v.shape == (19,) and v[-1] == 0.03
    assert v[:6].tolist() == list(TALL.coxa) and v[12:18].tolist() == list(TALL.tibia)


def test_a_query_on_a_context_with_small_scales_reads_that_context():
    cross = _cross()
    scores = cross.scores(NORMAL, 0.02, height_scale=1e-4, length_scale=1e-4)
    assert torch.allclose(scores, cross.rewards[:, 1])
    assert cross.rank(NORMAL, 0.02, 1e-4, 1e-4) == [1, 2, 0]
    # the same height on the other robot is far in the link lengths
    assert cross.rank(TALL, 0.02, 1e-4, 1e-4) == [1, 2, 0]
    assert cross.rank(TALL, 0.0, 1e-4, 1e-4) == [2, 1, 0]


def test_a_left_out_context_is_not_used_and_its_neighbour_answers():
    cross = _cross()
    others = torch.tensor([True, False, True, True])
    scores = cross.scores(NORMAL, 0.02, 1e-3, 1e-3, contexts=others)
    assert torch.allclose(scores, cross.rewards[:, 0])  # normal 0 m, nearest of the rest
    assert cross.rank(NORMAL, 0.02, 1e-3, 1e-3, others, gaits=[1, 2]) == [2, 1]


def test_wide_scales_average_every_context():
    cross = _cross()
    scores = cross.scores(NORMAL, 0.01, height_scale=1e6, length_scale=1e6)
    assert torch.allclose(scores, cross.rewards.mean(1))


def test_the_weights_interpolate_between_heights():
    cross = _cross()
    mid = cross.scores(NORMAL, 0.01, height_scale=0.01, length_scale=0.01)
    # halfway between the normal robot's two contexts, the tall robot's weigh nothing
    assert torch.allclose(mid, cross.rewards[:, :2].mean(1), atol=1e-9)


def test_bad_input_is_refused_with_the_field():
    cross = _cross()
    with pytest.raises(ValueError, match="height_scale=0"):
        cross.scores(NORMAL, 0.0, 0, 0.05)
    with pytest.raises(ValueError, match="length_scale=nan"):
        cross.scores(NORMAL, 0.0, 0.01, float("nan"))
    with pytest.raises(ValueError, match="no library context"):
        cross.scores(NORMAL, 0.0, 0.01, 0.05, contexts=torch.zeros(4, dtype=torch.bool))
    with pytest.raises(ValueError, match="want C and G x C"):
        CrossEvaluation((NORMAL,), torch.zeros(2), torch.zeros(3, 2))


def _ceiling_rows() -> list[dict]:
    # two cells, three gaits, two protocol seeds and two fresh ones
    rows = []
    protocol = {0: [0.1, 0.2], 1: [0.5, 0.6], 2: [0.9, 0.0]}
    fresh = {0: [0.3, 0.3], 1: [0.4, 0.5], 2: [0.0, 0.1]}
    for robot, height in (("normal", 0.0), ("normal", 0.02)):
        for g in range(3):
            for phase, values, base in (("protocol", protocol, 0), ("fresh", fresh, 200)):
                rows += [{"robot": robot, "height": height, "candidate": g, "phase": phase,
                          "seed": base + i, "reward": v} for i, v in enumerate(values[g])]
        rows += [{"robot": robot, "height": height, "method": "retrieval", "phase": "fresh",
                  "candidate": 0, "chosen": True, "seed": 200 + i, "reward": 0.3}
                 for i in range(2)]
    return rows


def test_transfer_keeps_the_best_protocol_median_of_its_top_gaits():
    rows = _ceiling_rows()
    cells = ("normal", 0.0), ("normal", 0.02)
    one, three = (0.01, 0.05, 1), (0.01, 0.05, 3)
    kept = transfer_choices([r for r in rows if "method" not in r],
                            {one: {c: [2, 1, 0] for c in cells},
                             three: {c: [2, 1, 0] for c in cells}})
    chosen = {(r["method"], r["height"]): r["candidate"] for r in kept}
    assert chosen[(transfer_method(one), 0.0)] == 2  # its top gait, no choosing
    assert chosen[(transfer_method(three), 0.0)] == 1  # protocol medians 0.45, 0.55, 0.15
    assert sorted(r["reward"] for r in kept if r["method"] == transfer_method(three)
                  and r["height"] == 0.0) == [0.4, 0.5]
    split = {cells[0]: "validation", cells[1]: "test"}
    best, gaps = choose_transfer(kept + [r for r in rows if "method" in r], [one, three], split)
    assert best == three and gaps[three] == pytest.approx(0.45 - 0.3)
    assert gaps[one] == pytest.approx(0.05 - 0.3)
