"""dcgait.adapt: the ask/tell loop's GP step, avoidance, recommendation, stopping rule and
refinement; the priors and maps; a tiny adaptation on real rollouts; the job and example."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest
import torch
from conftest import FAST, REPO, run

from dcgait.adapt import (
    Adaptation,
    GaitMap,
    ITEPrior,
    KernelRewardModel,
    LearnedPrior,
    RetrievalPrior,
    StridePrior,
    UnloadedPrior,
    context_vector,
    load_map,
    map_from_gaits,
    save_map,
)
from dcgait.adapt.loop import ResidualGP
from dcgait.cpg import param_bounds, tripod_params
from dcgait.evaluators import SerialEvaluator
from dcgait.features import FeatureSpec
from dcgait.library import DEFAULT_LIBRARY, BehaviorLibrary, load_libraries
from dcgait.robot import Morphology
from dcgait.sim import SimConfig, Terrain

LO, HI = param_bounds()


def random_gaits(n: int, seed: int = 0) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    return LO + (HI - LO) * torch.rand(n, 48, generator=g, dtype=torch.float64)


def two_clusters(n: int = 200, mean: float = 0.0) -> ITEPrior:
    """A map whose first half sits at duty factors ~0.2, the second at ~0.8, all predicted
    ``mean``: only trials can tell the halves apart."""
    g = torch.Generator().manual_seed(1)
    centre = torch.tensor([0.2] * (n // 2) + [0.8] * (n - n // 2), dtype=torch.float64)
    descriptors = (centre.unsqueeze(1) + 0.05 * torch.randn(n, 6, generator=g,
                                                            dtype=torch.float64)).clamp(0, 1)
    return ITEPrior(random_gaits(n), descriptors, torch.full((n,), mean, dtype=torch.float64),
                    sd=0.3)


@pytest.mark.filterwarnings("ignore:The model inputs are of type torch.float32")
@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_the_gp_step_prefers_the_region_with_good_trials(dtype):
    prior = two_clusters()
    loop = Adaptation(prior, refine=0, local_weight=0.0, dtype=dtype, stop_ratio=None)
    for i in (0, 1, 2):  # good trials in the first cluster ...
        loop.tell(prior.candidates().params[i], 0.6)
    for i in (100, 101, 102):  # ... bad ones in the second
        loop.tell(prior.candidates().params[i], -0.6)
    for _ in range(3):
        gait = loop.ask()
        assert int(gait.label.split()[1]) < 100, gait.label
        loop.tell(gait, 0.5)
    mean, _ = loop.predict([loop._gaits[5], loop._gaits[150]])
    assert float(mean[0]) > 0.2 > -0.2 > float(mean[1])


def test_tried_gaits_are_never_proposed_again():
    prior = ITEPrior(random_gaits(5), torch.rand(5, 6, dtype=torch.float64),
                     torch.linspace(0, 1, 5, dtype=torch.float64))
    loop = Adaptation(prior, refine=0, local_weight=0.0, stop_ratio=None, max_trials=10)
    asked = []
    for _ in range(5):
        gait = loop.ask()
        asked.append(gait.label)
        loop.tell(gait, 0.0)
    assert sorted(asked) == [f"map {i}" for i in range(5)]
    with pytest.raises(ValueError, match="every one of the 5 candidates has been tried"):
        loop.ask()


def test_best_follows_the_posterior_mean_not_the_luckiest_trial():
    params = random_gaits(2)
    prior = ITEPrior(params, torch.tensor([[0.1] * 6, [0.9] * 6], dtype=torch.float64),
                     torch.tensor([-1.0, 0.6], dtype=torch.float64), sd=0.3)
    loop = Adaptation(prior, refine=0, local_weight=0.0, noise_sd=0.3)
    loop.tell(params[0], 0.7)  # lucky: its prior and the noise say it is worse
    loop.tell(params[1], 0.5)
    assert loop.best().label == "map 1"
    mean, sd = loop.predict([loop.trials[0].gait, loop.trials[1].gait])
    assert float(mean[0]) < float(mean[1]) and bool((sd > 0).all())


def test_the_fast_posterior_equals_single_task_gps():
    prior = two_clusters(50)
    loop = Adaptation(prior, refine=8)
    for i in (0, 7, 30):
        loop.tell(prior.candidates().params[i], 0.1 * i)
    loop.ask()  # adds this ask's perturbations to the table
    x = torch.arange(len(loop.table.rows), dtype=torch.float64).unsqueeze(1).unsqueeze(1)
    model = loop._fitted()
    with torch.no_grad():
        fast = model.posterior(x)
        slow = super(ResidualGP, model).posterior(x)
    torch.testing.assert_close(fast.mean, slow.mean, rtol=0, atol=1e-9)
    torch.testing.assert_close(fast.variance, slow.variance, rtol=0, atol=1e-9)


def test_the_lcb_rule_recommends_the_gait_tried_more_over_one_lucky_trial():
    descriptors = torch.tensor([[0.0] * 6, [1.0] * 6], dtype=torch.float64)  # uncorrelated
    prior = ITEPrior(random_gaits(2), descriptors, torch.zeros(2, dtype=torch.float64),
                     sd=0.3)
    loops = {rule: Adaptation(prior, noise_sd=0.3, local_weight=0.0, recommend=rule)
             for rule in ("mean", "lcb")}
    for loop in loops.values():
        lucky = loop.ask()
        loop.tell(lucky, 1.2)
        steady = loop.ask()
        for _ in range(4):
            loop.tell(steady, 0.7)
    assert lucky.label != steady.label
    # posterior means 0.6 and 0.56; minus their SDs 0.39 and 0.43
    assert loops["mean"].best().label == lucky.label
    assert loops["lcb"].best().label == steady.label
    with pytest.raises(ValueError, match="recommend='max'"):
        Adaptation(prior, recommend="max")


def test_hold_keeps_the_first_gait_until_a_challenger_beats_it_by_its_noise():
    descriptors = torch.tensor([[0.0] * 6, [1.0] * 6], dtype=torch.float64)  # uncorrelated
    params = random_gaits(2)
    prior = ITEPrior(params, descriptors, torch.zeros(2, dtype=torch.float64), sd=0.3)

    def loop_after(hold: float, rewards: tuple[float, float]) -> Adaptation:
        loop = Adaptation(prior, noise_sd=0.3, local_weight=0.0, hold=hold)
        loop.tell(params[0], rewards[0])
        loop.tell(params[1], rewards[1])
        return loop

    # posterior means 0.2 and 0.45 (prior 0 with SD 0.3, one trial each of noise SD 0.3):
    # 0.25 apart, less than the difference's SD from the marginals, 0.3
    assert loop_after(0.0, (0.4, 0.9)).best().label == "map 1"
    assert loop_after(1.0, (0.4, 0.9)).best().label == "map 0"
    assert loop_after(1.0, (0.4, 1.4)).best().label == "map 1"  # 0.5 apart: it switches
    assert loop_after(1.0, (1.0, 0.4)).best().label == "map 0"  # the first is ahead anyway
    with pytest.raises(ValueError, match="hold=-1"):
        Adaptation(prior, hold=-1.0)


def test_the_stopping_rule():
    params = random_gaits(3)
    prior = ITEPrior(params, torch.tensor([[0.1] * 6, [0.5] * 6, [0.9] * 6],
                                          dtype=torch.float64),
                     torch.tensor([0.5, 0.2, 0.1], dtype=torch.float64), sd=0.3)
    loop = Adaptation(prior, refine=0, local_weight=0.0, stop_ratio=0.9, max_trials=3)
    assert loop.stop_reason is None
    loop.tell(loop.ask(), 0.5)  # the best prediction, confirmed: IT&E stops
    assert loop.stop_reason == "ratio" and loop.done
    patient = Adaptation(prior, refine=0, local_weight=0.0, stop_ratio=None, max_trials=2)
    patient.tell(patient.ask(), 0.5)
    assert patient.stop_reason is None
    patient.tell(patient.ask(), 0.0)
    assert patient.stop_reason == "budget"
    losing = ITEPrior(params, prior.candidates().features, -prior.candidates().mean, sd=0.3)
    loop = Adaptation(losing, refine=0, local_weight=0.0, stop_ratio=0.9, max_trials=3)
    loop.tell(loop.ask(), -0.1)
    assert loop.stop_reason is None  # a negative highest prediction never stops by the ratio


def test_refinement_leaves_the_map_inside_the_bounds():
    prior = two_clusters(20)
    loop = Adaptation(prior, refine=32, refine_sd=0.3, kappa=0.0, stop_ratio=None)
    loop.tell(prior.candidates().params[3], 2.0)  # far above every prediction
    for _ in range(19):  # the map's other gaits fall behind the incumbent's neighbourhood
        loop.tell(loop.ask(), -1.0)
    gait = loop.ask()
    assert gait.source == "refine" and gait.label == "refined from trial 1"
    assert bool(((gait.params >= LO) & (gait.params <= HI)).all())
    assert not bool((prior.candidates().params == gait.params).all(1).any())
    loop.tell(gait.params.clone(), 2.0)  # a told tensor is matched to the asked gait
    assert loop.trials[-1].gait is gait


def test_a_told_gait_the_loop_never_proposed_is_placed_by_the_prior():
    prior = two_clusters(20)
    loop = Adaptation(prior)
    trial = loop.tell(tripod_params(), 0.3, torch.full((6,), 0.25))
    assert trial.gait.source == "user"
    assert torch.equal(trial.gait.features, torch.full((6,), 0.25, dtype=torch.float64))
    with pytest.raises(ValueError, match="reward=nan"):
        loop.tell(tripod_params(), math.nan)
    with pytest.raises(ValueError, match="reward='fast'"):
        loop.tell(tripod_params(), "fast")
    assert loop.tell(tripod_params(), torch.tensor(0.5)).reward == 0.5
    with pytest.raises(ValueError, match=r"params\[0\] \(a0\)"):
        loop.tell(tripod_params() + 10, 0.0)


@pytest.mark.parametrize("kwargs, message", [
    ({"acquisition": "ei"}, "acquisition='ei'"), ({"max_trials": 0}, "max_trials=0"),
    ({"noise_sd": 0}, "noise_sd=0"), ({"stop_ratio": 1.5}, "stop_ratio=1.5"),
    ({"refine": -1}, "refine=-1"),
])
def test_bad_settings_are_one_line(kwargs, message):
    with pytest.raises(ValueError, match=message):
        Adaptation(two_clusters(10), **kwargs)


def test_qlognei_proposes_an_untried_gait():
    prior = two_clusters(40)
    loop = Adaptation(prior, acquisition="qlognei", refine=8)
    loop.tell(loop.ask(), 0.2)
    gait = loop.ask()
    assert gait is not loop.trials[0].gait


def test_retrieval_and_learned_priors():
    library = BehaviorLibrary.load(DEFAULT_LIBRARY)
    spec = FeatureSpec.from_dict(__import__("yaml").safe_load(
        (REPO / "dcgait/conf/features/expanded.yaml").read_text()))
    robot = Morphology.preset("tall").with_faults(["LM:missing"])
    retrieval = RetrievalPrior.from_library(library, spec, robot, 0.0, n=4)
    c = retrieval.candidates()
    assert len(c) == 4 and all(label.startswith("library tall") for label in c.labels)
    params = torch.stack([ex.params_tensor() for ex in library])
    contexts = torch.stack([context_vector(ex.morphology, ex.obstacle_height) for ex in library])
    rewards = torch.tensor([ex.reward for ex in library], dtype=torch.float64)
    model = KernelRewardModel.fit(params, contexts, rewards, max_points=20)
    learned = LearnedPrior(params[:5], torch.rand(5, 6, dtype=torch.float64), model,
                           context_vector(robot, 0.0), [f"g{i}" for i in range(5)])
    c = learned.candidates()
    assert c.mean.shape == (5,) and bool((c.sd > 0).all())
    assert Adaptation(learned).ask().source == "learned"


def test_the_unloaded_prior_lowers_the_gaits_that_stood_on_a_lost_leg():
    descriptors = torch.tensor([[0.5, 0.6, 0.5, 0.5, 0.5, 0.5],   # stood on LM
                                [0.5, 0.0, 0.5, 0.5, 0.5, 0.5],   # held LM up
                                [0.5, 0.3, 0.5, 0.5, 0.5, 0.5]], dtype=torch.float64)
    base = ITEPrior(random_gaits(3), descriptors,
                    torch.tensor([0.5, 0.4, 0.45], dtype=torch.float64), sd=0.2)
    lost = Morphology.preset("normal").with_faults(["LM:missing"]).missing_legs
    prior = UnloadedPrior(base, descriptors, lost, weight=1.0)
    # m - w * max(m) * duty of LM: 0.5 - 0.5 * 0.6, 0.4 - 0, 0.45 - 0.5 * 0.3
    assert prior.candidates().mean.tolist() == pytest.approx([0.2, 0.4, 0.3])
    assert Adaptation(prior).ask().label == "map 1"
    assert Adaptation(base).ask().label == "map 0"
    same = UnloadedPrior(base, descriptors, lost, weight=0.0).candidates()
    assert torch.equal(same.mean, base.candidates().mean)
    assert prior.source == "map" and prior.lengthscale == base.lengthscale
    for kwargs, message in [({"missing": (False,) * 6}, "at least one missing"),
                            ({"weight": -1.0}, "weight=-1.0"),
                            ({"descriptors": descriptors[:2]}, "descriptors must be 3 x 6")]:
        with pytest.raises(ValueError, match=message):
            UnloadedPrior(**{"base": base, "descriptors": descriptors, "missing": lost,
                             "weight": 1.0, **kwargs})


def test_maps_round_trip_and_bad_files_are_one_line(tmp_path):
    gait_map = GaitMap(random_gaits(3), torch.rand(3, 6, dtype=torch.float64),
                       torch.zeros(3, dtype=torch.float64))
    back = load_map(save_map(gait_map, tmp_path / "map.json"))
    assert torch.equal(back.params, gait_map.params) and back.labels[2] == "map 2"
    import numpy as np

    np.savez(tmp_path / "rep.npz", params=gait_map.params.numpy(),
             descriptors=gait_map.descriptors.numpy(), rewards=gait_map.rewards.numpy(),
             cells=np.arange(3))
    assert len(load_map(tmp_path / "rep.npz")) == 3
    (tmp_path / "bad.json").write_text('{"params": []}')
    with pytest.raises(ValueError, match=r"map .*bad.json: missing \['descriptors', 'rewards'\]"):
        load_map(tmp_path / "bad.json")


@pytest.fixture(scope="module")
def real_map(tmp_path_factory):
    """Eight library gaits measured once on the intact normal robot (real rollouts)."""
    library = BehaviorLibrary.load(DEFAULT_LIBRARY)
    params = torch.stack([ex.params_tensor() for ex in list(library)[:8]])
    with SerialEvaluator(SimConfig(duration=1.5, startup=0.5)) as ev:
        built = map_from_gaits(ev, Morphology.preset("normal"), Terrain(), params, [7])
    path = save_map(built, tmp_path_factory.mktemp("map") / "map.json")
    return built, path


def test_a_tiny_adaptation_on_pybullet_rollouts(real_map):
    built, _ = real_map
    robot = Morphology.preset("normal").with_faults(["LM:missing"])
    loop = Adaptation(ITEPrior(built.params, built.descriptors, built.rewards), refine=16,
                      stop_ratio=None, max_trials=4, seed=1)
    with SerialEvaluator(SimConfig(duration=1.5, startup=0.5)) as ev:
        while not loop.done:
            gait = loop.ask()
            rewards, duty = ev.evaluate_descriptors(robot, Terrain(), gait.params[None],
                                                    [100 + len(loop.trials)])
            loop.tell(gait, float(rewards[0]), duty[0])
    assert len(loop.trials) == 4
    assert loop.trials[0].descriptor[1] == 0  # the missing leg never touches
    best = loop.best()
    assert best.params.shape == (48,) and any(t.gait is best for t in loop.trials)
    assert max(t.reward for t in loop.trials) >= loop.trials[0].reward


def test_the_job_writes_trials_render_reads(real_map, tmp_path):
    _, path = real_map
    out = run("adapt.py", "damage=[LM:missing]", "design=ite", f"adapt.map={path}",
              "adapt.trials=3", "adapt.fresh_rollouts=2", "adapt.refine=8",
              "adapt.unload=1.0", "adapt.recommend=lcb", "render=true",
              f"hydra.run.dir={tmp_path}", *FAST)
    assert out.returncode == 0, out.stderr[-2000:]
    from PIL import Image

    for name in ("recovery.png", "gait.gif"):
        assert f"wrote {tmp_path / name}" in out.stdout
        with Image.open(tmp_path / name) as image:
            assert image.size[0] > 100 and image.size[1] > 100
    assert "prior ite: map " in out.stdout and "trial  source" in out.stdout
    assert "stood on LM (adapt.unload)" in out.stdout
    doc = json.loads((tmp_path / "adapt.json").read_text())
    assert 1 <= len(doc["beams"]) <= 3 and doc["robot"]["faults"] == [{"leg": "LM",
                                                                      "missing": True}]
    chosen = doc["beams"][doc["chosen"]]
    assert len(chosen["params"]) == 48 and len(doc["judged"]["rewards"]) == 2
    assert (tmp_path / "adapt.png").stat().st_size > 0
    from omegaconf import OmegaConf

    from dcgait.jobs.render import load_gait

    label, robot, _, params = load_gait(OmegaConf.create(
        {"source": str(tmp_path / "adapt.json"), "beam": None}))
    assert label == chosen["label"] and robot.missing_legs[1]
    assert params.tolist() == chosen["params"]


def test_the_unseen_design_starts_from_the_nearest_library_gait_and_holds_it(tmp_path):
    # the normal robot's name, the tall robot's tibiae: no repertoire of its own, so the
    # nearest preset's map
    out = run("adapt.py", "robot.tibia=[0.2,0.2,0.2,0.2,0.2,0.2]", "design=unseen",
              "adapt.repertoires=[]", "adapt.trials=2", "adapt.rollouts=1",
              "adapt.fresh_rollouts=1", "adapt.refine=8", "adapt.retrieved=2",
              f"hydra.run.dir={tmp_path}", *FAST)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "design unseen: 2 trials of 1 rollout(s)" in out.stdout
    assert "prior learned_library: " in out.stdout
    assert "over the map: the repertoire of the nearest preset, tall, " in out.stdout
    assert "and the 2 library gaits of the nearest contexts" in out.stdout
    doc = json.loads((tmp_path / "adapt.json").read_text())
    first = doc["beams"][0]
    assert doc["design"] == "unseen" and first["source"] == "start"
    # the start gait is a library gait, tried as it is in its library
    assert first["label"].startswith("start: nearest library ")
    example = load_libraries(doc["provenance"]["config"]["adapt"]["libraries"])[
        first["label"].removeprefix("start: nearest library ")]
    assert first["params"] == example.params_tensor().tolist()
    # the start gait is tried once; the second trial is the loop's own pick
    assert doc["beams"][1]["source"] != "start"


def test_the_designs_are_the_ones_the_studies_chose():
    """conf/design/damage.yaml and unseen.yaml are the committed studies' chosen designs,
    with the studies' budget of rollouts."""
    from omegaconf import OmegaConf

    conf = REPO / "dcgait" / "conf"
    for design, study, config in (("damage", "adapt", "adapt_study"),
                                  ("unseen", "adapt_transfer", "adapt_transfer")):
        job = OmegaConf.load(conf / "design" / f"{design}.yaml")
        studied = OmegaConf.load(conf / f"{config}.yaml").study
        chosen = json.loads((REPO / "results" / study / "checkpoint.json").read_text())
        spec = studied.designs[chosen["choice"]["design"]]
        for key, default in (("prior", None), ("rollouts", None), ("first", "prior"),
                             ("recommend", "mean"), ("hold", 0.0)):
            want = spec.get(key, default)
            assert job[key] == want or (key == "first" and want == "pre_damage"
                                        and job[key] == "prior"), (design, key)
        assert job.trials * job.rollouts == studied.trials
        assert job.local_weight == studied.local_weight and job.refine == studied.refine
        assert job.stop_ratio is None


@pytest.mark.parametrize("override, message", [
    ("adapt.trials=0", "error: adapt.trials=0: need an integer >= 1"),
    ("adapt.prior=oracle", "error: adapt.prior='oracle': choose one of ite, retrieval, learned, "
                           "learned_library"),
    ("adapt.first=best", "error: adapt.first='best': choose one of prior, start"),
    ("adapt.stop_ratio=2", "error: adapt.stop_ratio=2"),
    ("adapt.map=/nonexistent/map.npz", "error: map /nonexistent/map.npz: no such file"),
    ("adapt.recommend=max", "error: adapt.recommend='max': choose one of mean, lcb"),
    ("adapt.unload=-1", "error: adapt.unload=-1: need a finite number >= 0"),
    ("design=unseen adapt.unload=1", "error: adapt.unload=1: needs adapt.prior ite or learned"),
])
def test_the_job_rejects_bad_settings_with_one_line(tmp_path, override, message):
    out = run("adapt.py", *override.split(), f"hydra.run.dir={tmp_path}/run", *FAST)
    assert out.returncode == 2
    assert message in out.stderr and "Traceback" not in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "run").exists()


def test_the_example_runs():
    out = subprocess.run([sys.executable, str(REPO / "examples" / "ask_tell.py")],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "trial  1" in out.stdout and "stopped (" in out.stdout


def test_the_stride_prior_shortens_every_leg_and_keeps_the_ranking():
    descriptors = torch.rand(3, 6, dtype=torch.float64)
    base = ITEPrior(random_gaits(3), descriptors,
                    torch.tensor([0.5, 0.4, 0.45], dtype=torch.float64), sd=0.2)
    prior = StridePrior(base, 0.7)
    c, b = prior.candidates(), base.candidates()
    assert torch.allclose(c.params[:, 0::8], 0.7 * b.params[:, 0::8])
    rest = [i for i in range(48) if i % 8]
    assert torch.equal(c.params[:, rest], b.params[:, rest])
    assert torch.equal(c.mean, b.mean) and torch.equal(c.features, b.features)
    assert c.labels[0] == "map 0 (stride 0.7)" and prior.source == "map"
    assert torch.equal(Adaptation(prior).ask().params, c.params[0])
    with pytest.raises(ValueError, match=r"scale=1.5: need a number in \(0, 1\]"):
        StridePrior(base, 1.5)
