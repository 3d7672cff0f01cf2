"""Tests of dcgait.seeds: every part of a study draws its own seeds."""

from __future__ import annotations

import torch

from dcgait.seeds import SeedPlan


def test_the_parts_seed_ranges_are_disjoint_and_follow_the_base():
    plan = SeedPlan(1_000_000)
    parts = {"protocol": plan.protocol(64), "screen": plan.screen(64), "fresh": plan.fresh(64),
             "efficiency": plan.efficiency(64), "transfer": plan.transfer(64)}
    every = [s for seeds in parts.values() for s in seeds]
    assert len(set(every)) == len(every)
    assert plan.protocol(2) == [1_000_000, 1_000_001] and plan.fresh(1) == [1_000_200]
    assert SeedPlan(2_000_000).screen(1) == [2_000_100] and plan.transfer(1) == [1_000_600]


def test_generators_are_seeded_per_part_and_cell():
    plan = SeedPlan(7)
    draw = [g.initial_seed() for g in (plan.efficiency_generator(),
                                       plan.held_out_context_generator(),
                                       plan.held_out_robot_generator(0), plan.cell_generator(0, 0),
                                       plan.cell_generator(1, 0), plan.cell_generator(0, 1))]
    assert draw == [14, 307, 84, 7, 1007, 8]
    assert torch.equal(torch.rand(3, generator=plan.cell_generator(2, 3)),
                       torch.rand(3, generator=SeedPlan(7).cell_generator(2, 3)))
