from __future__ import annotations

import pytest
import torch

from dcgait.cpg import param_bounds, tripod_params
from dcgait.evaluators import SerialEvaluator
from dcgait.ga import GAConfig, RolloutFitness, SteadyStateGA
from dcgait.robot import PRESETS
from dcgait.sim import SimConfig, Terrain

LO, HI = param_bounds()
TARGET = LO + 0.3 * (HI - LO)


def quadratic(params: torch.Tensor) -> torch.Tensor:
    """A cheap synthetic fitness with its optimum at TARGET."""
    return -(((params - TARGET) / (HI - LO)) ** 2).sum(dim=1)


CONFIG = GAConfig(population=20, generations=8, offspring=5, rollouts=1)


def test_ga_improves_and_never_loses_its_best():
    ga = SteadyStateGA(quadratic, CONFIG, seed=0)
    best, score = ga.run(progress=False)
    bests = [h["best"] for h in ga.history]
    assert len(ga.history) == CONFIG.generations + 1
    assert all(b2 >= b1 for b1, b2 in zip(bests, bests[1:]))
    assert bests[-1] > bests[0] + 0.5
    assert score == pytest.approx(float(quadratic(best[None])[0]))
    assert ((best >= LO) & (best <= HI)).all()


def test_same_seed_same_result_and_other_seed_differs():
    a = SteadyStateGA(quadratic, CONFIG, seed=3).run(progress=False)
    b = SteadyStateGA(quadratic, CONFIG, seed=3).run(progress=False)
    c = SteadyStateGA(quadratic, CONFIG, seed=4).run(progress=False)
    assert torch.equal(a[0], b[0]) and a[1] == b[1]
    assert not torch.equal(a[0], c[0])


class Interrupt(Exception):
    pass


def test_killed_and_resumed_run_equals_uninterrupted(tmp_path):
    full = SteadyStateGA(quadratic, CONFIG, seed=5).run(progress=False)
    calls = {"n": 0}

    def dies_in_generation_4(params):
        calls["n"] += 1
        if calls["n"] == 1 + 3 * 4 + 2:  # initial + 3 generations x 4 steps + 2 steps
            raise Interrupt
        return quadratic(params)

    ckpt = tmp_path / "ga.pt"
    with pytest.raises(Interrupt):
        SteadyStateGA(dies_in_generation_4, CONFIG, seed=5, checkpoint=ckpt).run(progress=False)
    state = torch.load(ckpt, weights_only=True)
    assert state["generation"] == 3
    resumed = SteadyStateGA(quadratic, CONFIG, seed=5, checkpoint=ckpt).run(progress=False)
    assert torch.equal(resumed[0], full[0]) and resumed[1] == full[1]


def test_resume_with_other_settings_is_refused(tmp_path):
    ckpt = tmp_path / "ga.pt"
    SteadyStateGA(quadratic, CONFIG, seed=0, checkpoint=ckpt).run(progress=False)
    with pytest.raises(ValueError, match="other GA settings or seed"):
        SteadyStateGA(quadratic, CONFIG, seed=1, checkpoint=ckpt).run(progress=False)
    ckpt.write_bytes(b"garbage")
    with pytest.raises(ValueError, match="unreadable.*delete it"):
        SteadyStateGA(quadratic, CONFIG, seed=0, checkpoint=ckpt).run(progress=False)


@pytest.mark.parametrize("field,value,match", [
    ("population", 1, "ga.population"), ("offspring", 3, "must divide"),
    ("tournament", 0, "ga.tournament"), ("mutation_rate", 2.0, "mutation_rate"),
    ("rollouts", 0, "ga.rollouts")])
def test_bad_settings(field, value, match):
    with pytest.raises(ValueError, match=match):
        GAConfig(**{**CONFIG.to_dict(), field: value})


def test_tensorboard_logs_fitness_and_histograms(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    SteadyStateGA(quadratic, CONFIG, seed=0, log_dir=tmp_path).run(progress=False)
    acc = EventAccumulator(str(tmp_path), size_guidance={"histograms": 0, "scalars": 0})
    acc.Reload()
    assert {"ga/best_fitness", "ga/median_fitness"} <= set(acc.Tags()["scalars"])
    assert {"params/a", "params/b", "params/k"} <= set(acc.Tags()["histograms"])
    assert len(acc.Scalars("ga/best_fitness")) == CONFIG.generations + 1


def test_tiny_real_simulation_run_resumes_exactly(tmp_path):
    sim = SimConfig(duration=0.5, startup=0.0)
    fitness = RolloutFitness(SerialEvaluator(sim), PRESETS["normal"], Terrain(), [0])
    tiny = GAConfig(population=4, generations=2, offspring=2, tournament=2, rollouts=1,
                    include_tripod=True)
    full = SteadyStateGA(fitness, tiny, seed=1).run(progress=False)
    ckpt = tmp_path / "ga.pt"
    first = SteadyStateGA(fitness, GAConfig(**{**tiny.to_dict()}), seed=1, checkpoint=ckpt)
    first.config = GAConfig(**{**tiny.to_dict(), "generations": 1})  # stop after one
    first.run(progress=False)
    state = torch.load(ckpt, weights_only=True)
    state["config"] = tiny.to_dict()  # as if the 2-generation run had been killed here
    torch.save(state, ckpt)
    resumed = SteadyStateGA(fitness, tiny, seed=1, checkpoint=ckpt).run(progress=False)
    assert torch.equal(resumed[0], full[0]) and resumed[1] == full[1]
    assert torch.equal(full[0], tripod_params()) or full[1] >= fitness(
        tripod_params()[None])[0]
