"""Tests of dcgait.ga: the steady-state GA, its checkpoints, resampling and warm starts."""

from __future__ import annotations

import pytest
import torch
from conftest import CONFIG, HI, LO, TARGET, quadratic

from dcgait.cpg import tripod_params
from dcgait.evaluators import SerialEvaluator
from dcgait.ga import GAConfig, RolloutFitness, SteadyStateGA
from dcgait.robot import PRESETS
from dcgait.sim import SimConfig, Terrain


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
    acc = EventAccumulator(str(tmp_path), size_guidance={"histograms": 0, "scalars": 0,
                                                         "images": 0})
    acc.Reload()
    assert {"ga/best_fitness", "ga/median_fitness"} <= set(acc.Tags()["scalars"])
    assert {"params/a", "params/b", "params/k"} <= set(acc.Tags()["histograms"])
    assert "ga/best_gait_cycles" in acc.Tags()["images"]
    image = acc.Images("ga/best_gait_cycles")[-1]
    assert (image.width, image.height) == (6 * 64, 64)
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


class NoisyQuadratic:
    """:func:`quadratic` plus, per rollout seed, a smooth random function of the parameters
    (random Fourier features): a gait's luck depends on the gait and the seed, so a GA that
    scores every step on the same seeds can learn those seeds' favourites."""

    def __init__(self, scale: float = 0.5, rollouts: int = 3) -> None:
        self.scale, self.rollouts = scale, rollouts

    def rewards(self, params: torch.Tensor, step: int | None = None) -> torch.Tensor:
        x = (params - LO) / (HI - LO)
        columns = []
        for r in range(self.rollouts):
            g = torch.Generator().manual_seed(r if step is None else 1000 * (step + 1) + r)
            w = 4.0 * torch.randn(48, generator=g, dtype=torch.float64)
            phase = 2 * torch.pi * torch.rand(1, generator=g, dtype=torch.float64)
            columns.append(quadratic(params) + self.scale * torch.cos(x @ w + phase))
        return torch.stack(columns, dim=1)

    def __call__(self, params: torch.Tensor) -> torch.Tensor:
        return self.rewards(params).median(dim=1).values


NOISY = GAConfig(population=20, generations=8, offspring=5, rollouts=3)


def killed_at_step(config: GAConfig, seed: int, step: int, checkpoint) -> None:
    """A resampled GA run on :class:`NoisyQuadratic` killed as its step ``step`` starts."""
    fitness = NoisyQuadratic()
    original = fitness.rewards

    def dies(params, at=None):
        if at == step:
            raise Interrupt
        return original(params, at)

    fitness.rewards = dies
    with pytest.raises(Interrupt):
        SteadyStateGA(fitness, config, seed=seed, checkpoint=checkpoint).run(progress=False)


def test_resampling_shrinks_the_overfit_of_the_training_fitness():
    """On fixed seeds the GA's best fitness overstates its true fitness by more than when
    each step resamples and the leaders are re-rolled (averaged over six GA seeds)."""
    def overfit(config):
        gaps = []
        for seed in range(6):
            best, score = SteadyStateGA(NoisyQuadratic(), config, seed=seed).run(progress=False)
            gaps.append(score - float(quadratic(best[None])[0]))
        return sum(gaps) / len(gaps)

    fixed = overfit(NOISY)
    resampled = overfit(GAConfig(**{**NOISY.to_dict(), "reevaluate": 5}))
    assert fixed > 0.3
    assert resampled < 0.7 * fixed


def test_resampled_leaders_rest_on_many_rollouts_and_resume_exactly(tmp_path):
    config = GAConfig(**{**NOISY.to_dict(), "reevaluate": 3})
    ga = SteadyStateGA(NoisyQuadratic(), config, seed=2)
    full = ga.run(progress=False)
    counts = ga.rollout_counts(3)
    assert all(c > config.rollouts and c % config.rollouts == 0 for c in counts)
    assert max(len(r) for r in ga.samples) > 3 * config.rollouts
    assert full[1] == pytest.approx(float(ga.samples[int(torch.argmax(ga.scores))].median()),
                                    abs=1.0) and full[1] == float(ga.scores.max())

    ckpt = tmp_path / "ga.pt"
    killed_at_step(config, 2, 2 * 4 + 1, ckpt)  # the first step of generation 3
    assert torch.load(ckpt, weights_only=True)["generation"] == 2
    resumed = SteadyStateGA(NoisyQuadratic(), config, seed=2, checkpoint=ckpt).run(progress=False)
    assert torch.equal(resumed[0], full[0]) and resumed[1] == full[1]
    again = SteadyStateGA(NoisyQuadratic(), config, seed=2, checkpoint=ckpt)
    assert again.run(progress=False)[1] == full[1]  # a finished run is not re-rolled again
    assert again.step == ga.step


def test_resampled_real_rollouts_use_each_steps_seeds():
    from dcgait.plans import confirmation_seeds, ga_rollout_seeds, resampled_seeds

    sim = SimConfig(duration=0.5, startup=0.0)
    seen = []

    class Recording(SerialEvaluator):
        def evaluate(self, morphology, terrain, params, seeds):
            seen.append(sorted(set(seeds)))
            return super().evaluate(morphology, terrain, params, seeds)

    fitness = RolloutFitness(Recording(sim), PRESETS["normal"], Terrain(), [0],
                             lambda step: resampled_seeds(7, 1, step))
    tiny = GAConfig(population=4, generations=1, offspring=2, tournament=2, rollouts=1,
                    reevaluate=2)
    SteadyStateGA(fitness, tiny, seed=1).run(progress=False)
    assert seen == [[resampled_seeds(7, 1, step)[0]] for step in range(4)]
    assert set(resampled_seeds(7, 3, 40)).isdisjoint(
        ga_rollout_seeds(7, 50) + confirmation_seeds(7, 50) + list(range(1_000_000, 1_100_000)))


# -- the warm-started GA ------------------------------------------------------------------


def test_a_warm_start_is_the_first_member_and_its_mutants_the_rest():
    start = LO + 0.7 * (HI - LO)
    ga = SteadyStateGA(quadratic, GAConfig(population=20, generations=0, offspring=5,
                                           rollouts=1), seed=0, initial=start)
    ga.run(progress=False)
    assert torch.equal(ga.population[0], start)
    moved = (ga.population[1:] != start).sum(dim=1)
    # each mutant changes a few genes (rate 0.15 of 48), none leaves the ranges
    assert (moved >= 1).float().mean() > 0.9 and moved.float().mean() < 16
    assert ((ga.population >= LO) & (ga.population <= HI)).all()
    assert not torch.equal(ga.population[1], ga.population[2])


def test_a_warm_start_is_never_lost_and_starts_ahead_of_a_cold_run():
    near = LO + 0.32 * (HI - LO)  # close to the optimum at 0.3
    warm = SteadyStateGA(quadratic, CONFIG, seed=0, initial=near)
    best, score = warm.run(progress=False)
    assert score >= float(quadratic(near[None])[0])
    cold = SteadyStateGA(quadratic, CONFIG, seed=0)
    cold.run(progress=False)
    assert warm.history[0]["best"] > cold.history[-1]["best"]
    assert torch.equal(SteadyStateGA(quadratic, CONFIG, seed=0, initial=near).run(
        progress=False)[0], best)
    assert (best - TARGET).abs().max() < (near - TARGET).abs().max() + 1e-12


@pytest.mark.parametrize("initial,message", [
    (torch.zeros(47), "expected k x 48 gaits"),
    (torch.zeros(21, 48), "1 <= k <= ga.population=20"),
    (HI + 1.0, "outside the parameter ranges"),
])
def test_a_bad_warm_start_is_one_line(initial, message):
    with pytest.raises(ValueError, match=message):
        SteadyStateGA(quadratic, CONFIG, initial=initial)


def test_shrunk_fitness_is_an_honest_estimate_of_the_best_gait():
    """With the resampled fitness alone the best member's fitness still overstates its true
    fitness (the luckiest of hundreds of noisy draws); the posterior mean (``shrink``) cuts
    that by more than half, over twelve GA seeds on the paper's GA settings."""
    paper = GAConfig(population=50, generations=10, offspring=25, rollouts=3, reevaluate=5)

    def overfit(config):
        gaps = []
        for seed in range(12):
            best, score = SteadyStateGA(NoisyQuadratic(scale=0.35), config,
                                        seed=seed).run(progress=False)
            gaps.append(score - float(quadratic(best[None])[0]))
        return sum(gaps) / len(gaps)

    resampled = overfit(paper)
    shrunk = overfit(GAConfig(**{**paper.to_dict(), "shrink": True}))
    assert resampled > 0.1
    assert shrunk < 0.5 * resampled


def test_shrink_needs_resampling_and_resumes_exactly(tmp_path):
    with pytest.raises(ValueError, match="ga.shrink needs ga.reevaluate"):
        GAConfig(shrink=True)
    config = GAConfig(**{**NOISY.to_dict(), "reevaluate": 3, "shrink": True})
    full = SteadyStateGA(NoisyQuadratic(), config, seed=4).run(progress=False)
    ckpt = tmp_path / "ga.pt"
    killed_at_step(config, 4, 4 + 1, ckpt)  # the first step of generation 2
    resumed = SteadyStateGA(NoisyQuadratic(), config, seed=4, checkpoint=ckpt).run(progress=False)
    assert torch.equal(resumed[0], full[0]) and resumed[1] == full[1]
