"""Tests of dcgait.factor_graph: the factorized model, its training, checkpoints and the CLI."""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch
import yaml
from conftest import NORMAL, random_robots, synthetic_levels, synthetic_library
from hypothesis import given, settings
from hypothesis import strategies as st

from dcgait.baselines import context_key, leave_one_out, split_contexts
from dcgait.cpg import param_kinds
from dcgait.export import query_beams
from dcgait.factor_graph import (
    CheckpointError,
    FactorGraph,
    Scorer,
    load_checkpoint,
    save_checkpoint,
)
from dcgait.features import Discretization, FeatureSpec
from dcgait.training import LabelledSet, TrainConfig, nearest_level_accuracy, train

ROOT = Path(__file__).resolve().parent.parent

#: 2 x 15 x 48 x 8 = 11,520 weights: small enough to build product feature vectors.
TINY = {
    "levels": 4,
    "value": {"equal": [0, 3], "at_least": [1, 2], "near": [1]},
    "context": {"behaviors": ["walk"], "obstacle_height": [0.02],
                "leg": {"tibia": [0.18]}},
}
#: Quick to train: 2 x 63 x 48 x 24 weights (conf/features/small.yaml).
SMALL = yaml.safe_load((ROOT / "dcgait" / "conf" / "features" / "small.yaml").read_text())
FAST = {"epochs": 30, "lr": 0.05, "log_every": 5, "histogram_every": 10}


@pytest.fixture(scope="module", autouse=True)
def one_thread():
    """Train on one thread: on a shared two-core machine a second intra-op thread that gets
    descheduled stalls every parallel op (10x slower here), and results are reproducible."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


@pytest.fixture(scope="module")
def paper() -> FeatureSpec:
    paper = ROOT / "dcgait/conf/features/paper.yaml"
    return FeatureSpec.from_dict(yaml.safe_load(paper.read_text()))


@pytest.fixture(scope="module")
def small_data() -> LabelledSet:
    return LabelledSet.from_library(synthetic_library(12, seed=0), FeatureSpec(SMALL),
                                    Discretization())


def random_model(spec: FeatureSpec, dtype: torch.dtype, seed: int = 0) -> FactorGraph:
    model = FactorGraph(spec, dtype=dtype)
    with torch.no_grad():
        model.W.normal_(generator=torch.Generator().manual_seed(seed))
    return model


def naive_scores(model: FactorGraph, context: torch.Tensor) -> torch.Tensor:
    """Scores as h2sl forms them: a Cartesian-product feature vector per (phi, p, l, x),
    dotted with the flat weights (index i·J·K·L + j·K·L + k·L + l)."""
    two, v, p, c = model.spec.counts
    levels = model.spec.levels
    eye_phi, eye_p = torch.eye(two, dtype=context.dtype), torch.eye(p, dtype=context.dtype)
    g = model.spec.value_features(context.dtype)
    w = model.W.flatten()
    out = torch.empty(context.shape[0], two, p, levels, dtype=context.dtype)
    for b, x in enumerate(context):
        features = torch.stack([
            torch.kron(torch.kron(torch.kron(eye_phi[phi], g[q, l]), eye_p[q]), x)
            for phi in range(two) for q in range(p) for l in range(levels)])
        out[b] = (features @ w).reshape(two, p, levels)
    return out


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
@pytest.mark.parametrize("batch", [2, 6])  # below / above the contraction-order switch
@pytest.mark.parametrize("output", ["log_p", "log_odds"])
def test_factorized_equals_cartesian_product_features(dtype, batch, output):
    spec = FeatureSpec(TINY)
    assert spec.counts == (2, 15, 48, 8)
    model = random_model(spec, dtype)
    g = torch.Generator().manual_seed(1)
    context = (torch.rand(batch, 8, generator=g) < 0.5).to(dtype)
    tol = {"atol": 1e-6, "rtol": 1e-6} if dtype == torch.float64 else {"atol": 1e-4,
                                                                     "rtol": 1e-5}

    def reference(scores: torch.Tensor) -> torch.Tensor:
        if output == "log_p":
            return scores.log_softmax(dim=1)
        return scores[:, 1] - scores[:, 0]

    factorized = getattr(model, output)(context)
    coefficients = torch.randn(factorized.shape, generator=g).to(dtype)
    (coefficients * factorized).sum().backward()
    grad = model.W.grad.clone()
    model.W.grad = None
    naive = naive_scores(model, context)
    expected = reference(naive)
    (coefficients * expected).sum().backward()

    assert factorized.shape == ((batch, 2, 48, 4) if output == "log_p" else (batch, 48, 4))
    torch.testing.assert_close(factorized, expected, **tol)
    torch.testing.assert_close(grad, model.W.grad, **tol)
    torch.testing.assert_close(model.log_p_true(context), naive.log_softmax(dim=1)[:, 1], **tol)


@pytest.mark.filterwarnings("ignore:`torch.jit.script` is deprecated")
@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_scorer_equals_log_p_true(paper, dtype):
    model = random_model(paper, dtype)
    context = (torch.rand(5, 132, generator=torch.Generator().manual_seed(2)) < 0.5).to(dtype)
    scorer = model.scorer()
    expected = model.log_p_true(context).detach()
    tol = 1e-9 if dtype == torch.float64 else 1e-3
    torch.testing.assert_close(scorer(context), expected, atol=tol, rtol=tol)
    scripted = torch.jit.script(scorer)
    torch.testing.assert_close(scripted(context), scorer(context))
    assert isinstance(scorer, Scorer) and scorer.table.shape == (48, 21, 132)


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_scorer_equals_log_p_true_on_random_contexts(seed):
    model = random_model(FeatureSpec(TINY), torch.float64, seed=seed % 100)
    g = torch.Generator().manual_seed(seed)
    context = (torch.rand(3, 8, generator=g) < 0.5).double()
    torch.testing.assert_close(model.scorer()(context), model.log_p_true(context).detach())


def test_zero_weights_are_uniform(paper):
    model = FactorGraph(paper)
    assert model.W.shape == (2, 180, 48, 132) and model.W.count_nonzero() == 0
    log_p = model.log_p_true(torch.ones(1, 132))
    torch.testing.assert_close(log_p, torch.full((1, 48, 21), -0.6931471805599453))


def test_paper_spec_learns_a_rule_of_height_and_tibia(paper):
    # Train on some (robot, height) pairs, test on pairs never seen together.
    library = synthetic_library(40, seed=0)
    seen = {(ex.morphology.name, ex.obstacle_height) for ex in library}
    held_out = [ex for ex in synthetic_library(400, seed=5)
                if (ex.morphology.name, ex.obstacle_height) not in seen]
    discretization = Discretization()
    model, metrics = train(FactorGraph(paper), LabelledSet.from_library(library, paper,
                                                                        discretization))
    test = LabelledSet.from_library(held_out, paper, discretization)
    assert metrics["converged"] and metrics["nearest_level_accuracy"] == 1.0
    assert len(test.example_levels) > 40
    assert nearest_level_accuracy(model, test) >= 0.95
    best = model.log_p_true(test.contexts)[test.example_context].argmax(-1)
    hits = (best == test.example_levels).double()
    kinds = torch.tensor(param_kinds())
    # a follows the height and b the tibia, not a constant (guessing gets ~1/3, ~1/4).
    assert hits[:, kinds == 0].mean() >= 0.8 and hits[:, kinds == 1].mean() >= 0.9


def test_training_is_deterministic_for_a_seed(small_data):
    cfg = FAST | {"batch_size": 3000}  # several minibatches, so the order matters
    w1 = train(FactorGraph(small_data.spec), small_data, cfg, seed=3)[0].W
    w2 = train(FactorGraph(small_data.spec), small_data, cfg, seed=3)[0].W
    w3 = train(FactorGraph(small_data.spec), small_data, cfg, seed=4)[0].W
    assert torch.equal(w1, w2)
    assert not torch.equal(w1, w3)


@pytest.mark.parametrize("optimizer", ["adam", "sgd"])
def test_optimizers_reduce_the_loss(small_data, optimizer):
    cfg = FAST | {"optimizer": optimizer, "epochs": 10, "lr": 0.05 if optimizer == "adam"
                  else 1.0, "dtype": "float64"}
    model, metrics = train(FactorGraph(small_data.spec), small_data, cfg)
    assert model.W.dtype == torch.float64
    assert metrics["loss"] < 0.6 and metrics["nearest_level_accuracy"] > 0.3


def test_true_class_weight_raises_the_true_probabilities(small_data):
    def p_true(weight: float) -> tuple[float, float]:
        model = train(FactorGraph(small_data.spec), small_data,
                      FAST | {"true_class_weight": weight})[0]
        d = small_data
        p = model.log_p_true(d.contexts)[d.context, d.parameter, d.level].exp()
        return p[d.label == 1].mean().item(), p[d.label == 0].mean().item()

    (true_rows, false_rows), (true_weighted, false_weighted) = p_true(1.0), p_true(20.0)
    assert true_weighted > true_rows + 0.03 and false_weighted > false_rows


def test_tensorboard_events_hold_scalars_histograms_and_hparams(small_data, tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    train(FactorGraph(small_data.spec), small_data, FAST, log_dir=tmp_path)
    events = EventAccumulator(str(tmp_path), size_guidance={"scalars": 0, "histograms": 0})
    events.Reload()
    tags = events.Tags()
    for scalar in ("train/loss", "train/nll", "train/nearest_level_accuracy",
                   "weights/norm_value_a", "weights/norm_value_b", "weights/norm_value_k",
                   "weights/norm_context_behavior", "weights/norm_context_obstacle_height",
                   "weights/norm_context_leg_tibia", "weights/norm_all"):
        assert scalar in tags["scalars"], scalar
    assert {"factor/a", "factor/b", "factor/k"} <= set(tags["histograms"])
    loss = [e.value for e in events.Scalars("train/loss")]
    assert len(loss) == 6 and loss[-1] < loss[0]
    assert "_hparams_/experiment" in events.PluginTagToContent("hparams")


def test_newton_logs_each_iteration_and_context_l2_reaches_the_hparams(small_data, tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    _, metrics = train(FactorGraph(small_data.spec), small_data,
                       {"optimizer": "newton", "dtype": "float64", "context_l2": 1e-2},
                       log_dir=tmp_path)
    events = EventAccumulator(str(tmp_path), size_guidance={"scalars": 0})
    events.Reload()
    gradient = [e.value for e in events.Scalars("train/gradient_norm")]
    loss = [e.value for e in events.Scalars("train/loss")]
    assert len(gradient) == metrics["epochs"] + 1 and gradient[-1] < 1e-6 < gradient[0]
    assert loss[-1] == pytest.approx(metrics["loss"]) and loss[-1] < loss[0]
    assert "_hparams_/experiment" in events.PluginTagToContent("hparams")


def test_checkpoint_round_trip(small_data, tmp_path):
    model = train(FactorGraph(small_data.spec), small_data, FAST | {"epochs": 3})[0]
    provenance = {"config": {"train": {"lr": 0.05}}, "seed": 0, "git_revision": None}
    path = save_checkpoint(tmp_path / "model.pt", model, provenance)
    assert list(tmp_path.iterdir()) == [path]  # no temporary left behind
    assert set(torch.load(path, weights_only=True)) >= {"state_dict", "spec", "provenance"}
    loaded, prov = load_checkpoint(path, spec=small_data.spec)
    assert torch.equal(loaded.W, model.W) and loaded.spec == model.spec
    assert torch.equal(loaded.discretization.values, Discretization().values)
    assert prov == provenance
    x = small_data.contexts.float()
    assert torch.equal(loaded.log_p_true(x), model.log_p_true(x))


def test_the_model_owns_its_discretization_and_answers_beams(small_data):
    from dcgait.robot import PRESETS
    from dcgait.search import beam_search

    model = train(FactorGraph(small_data.spec), small_data, FAST | {"epochs": 3})[0]
    assert torch.equal(model.discretization.values,
                       Discretization(small_data.spec.levels).values)
    levels, params, log_likelihood = model.beams(PRESETS["tall"], 0.02, width=5)
    table = model.context_table(PRESETS["tall"], 0.02)
    assert table.shape == (48, small_data.spec.levels) and table.dtype == torch.float64
    top, top_log_likelihood = beam_search(table, 5)
    expected = (top, model.discretization.to_values(top).double(), top_log_likelihood)
    assert levels.shape == (5, 48) and params.dtype == torch.float64
    assert all(torch.equal(a, b) for a, b in zip((levels, params, log_likelihood), expected))
    assert torch.equal(params, model.discretization.to_values(levels).double())


def test_checkpoint_errors(small_data, paper, tmp_path):
    model = FactorGraph(small_data.spec)
    path = save_checkpoint(tmp_path / "model.pt", model, {})
    (tmp_path / "text.pt").write_text("hello")
    torch.save({"weights": torch.zeros(3)}, tmp_path / "other.pt")
    for name, message in [
        ("missing.pt", r"no such file \(retrain with dcgait train\)"),
        ("text.pt", "not a readable torch checkpoint"),
        ("other.pt", "not a dcgait factor-graph checkpoint"),
    ]:
        with pytest.raises(CheckpointError, match=message):
            load_checkpoint(tmp_path / name)
    with pytest.raises(CheckpointError, match=r"features differ\); retrain"):
        load_checkpoint(path, spec=paper)
    # A spec that no longer matches the stored weights (e.g. edited counts).
    payload = torch.load(path, weights_only=True)
    payload["spec"]["context"]["obstacle_height"].append(0.06)
    torch.save(payload, tmp_path / "edited.pt")
    with pytest.raises(CheckpointError, match=r"weights W have shape .*retrain"):
        load_checkpoint(tmp_path / "edited.pt")
    # Feature definitions that changed under a stored table.
    payload = torch.load(path, weights_only=True)
    payload["state_dict"]["value_features"][0, 0, 0] = 0.0
    torch.save(payload, tmp_path / "table.pt")
    with pytest.raises(CheckpointError, match="value-feature table differs"):
        load_checkpoint(tmp_path / "table.pt")
    assert issubclass(CheckpointError, ValueError)
    with pytest.raises(ValueError, match="plain data"):
        save_checkpoint(tmp_path / "x.pt", model, {"when": object()})


def test_train_rejects_bad_settings_and_mismatched_specs(small_data, paper):
    with pytest.raises(ValueError, match=r"unknown setting\(s\) \['learning_rate'\]"):
        TrainConfig.from_mapping({"learning_rate": 0.1})
    with pytest.raises(ValueError, match="train.optimizer"):
        TrainConfig(optimizer="bfgs")
    with pytest.raises(ValueError, match="train.context_l2=0"):
        TrainConfig(context_l2=0)
    with pytest.raises(ValueError, match="train.context_l2 needs train.l2 > 0"):
        train(FactorGraph(small_data.spec), small_data, {"l2": 0.0, "context_l2": 1e-3})
    with pytest.raises(ValueError, match="encoded with"):
        train(FactorGraph(paper), small_data, FAST)


def test_nearest_level_accuracy_and_leave_one_out(small_data):
    # Zero weights tie every level; argmax takes level 0, the true level of no example.
    assert nearest_level_accuracy(FactorGraph(small_data.spec), small_data) == pytest.approx(
        float((small_data.example_levels == 0).double().mean()))
    library = synthetic_library(4, seed=1)
    result = leave_one_out(library, small_data.spec, Discretization(), FAST | {"epochs": 5})
    assert set(result["per_example"]) == set(library.ids())
    assert all(0.0 <= result[k] <= 1.0 for k in ("accuracy", "context_free", "retrieval"))
    # Every example with one gait: the most common level and the nearest gait are right.
    same = [dataclasses.replace(e, params=library.examples[0].params) for e in library]
    both = leave_one_out(same, small_data.spec, Discretization(), FAST | {"epochs": 1},
                         by="context")
    assert both["context_free"] == both["retrieval"] == 1.0
    # Two GA runs of one context leave together: the other one's gait is not in training.
    twin = dataclasses.replace(library.examples[0], id="twin", params=library.examples[1].params)
    held = leave_one_out([*library, twin], small_data.spec, Discretization(),
                         FAST | {"epochs": 1}, by="context")["per_example"]
    assert set(held) == {*library.ids(), "twin"}
    with pytest.raises(ValueError, match="by="):
        leave_one_out(library, small_data.spec, Discretization(), by="robot")


def test_validation_and_test_contexts_split_and_hold_out_only_their_own(small_data):
    library = synthetic_library(9, seed=2)
    keys = list(dict.fromkeys(context_key(e) for e in library))
    validation, test = split_contexts(library, seed=0)
    assert sorted(validation + test) == sorted(keys) and not set(validation) & set(test)
    assert len(validation) == (len(keys) + 1) // 2
    assert split_contexts(library, seed=0) == (validation, test)
    assert split_contexts(library, seed=1) != (validation, test)
    result = leave_one_out(library, small_data.spec, Discretization(), FAST | {"epochs": 2},
                           by="context", contexts=test)
    assert {context_key(e) for e in library if e.id in result["per_example"]} == set(test)
    with pytest.raises(ValueError, match="none of the given contexts"):
        leave_one_out(library, small_data.spec, Discretization(), contexts=[("run", "{}", 0)])


def test_train_script_writes_a_checkpoint_and_fails_in_one_line(tmp_path):
    library = tmp_path / "library.json"
    synthetic_library(3, seed=0, robots=tuple(random_robots(3))).save(library)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    script = [sys.executable, "-m", "dcgait.jobs.train", "features=small",
              "train.epochs=3", f"hydra.run.dir={tmp_path / 'run'}"]
    ok = subprocess.run(script + [f"library.path={library}"], capture_output=True, text=True,
                        env=env, cwd=tmp_path, timeout=120)
    assert ok.returncode == 0, ok.stderr
    assert "nearest-level accuracy" in ok.stdout
    model, provenance = load_checkpoint(tmp_path / "run" / "model.pt")
    assert provenance["config"]["train"]["epochs"] == 3 and provenance["seed"] == 0
    assert provenance["git_revision"] and "date" in provenance
    assert list((tmp_path / "run" / "tensorboard").glob("events.out.tfevents.*"))
    bad = subprocess.run(script + [f"library.path={tmp_path / 'none.json'}"],
                         capture_output=True, text=True, env=env, cwd=tmp_path, timeout=120)
    assert bad.returncode == 2
    assert bad.stderr.strip().startswith("error: library") and "\n" not in bad.stderr.strip()
    held = subprocess.run(script + [f"library.path={library}", "held_out=true",
                                    "held_out_l2=[1e-4,1e-1]", "held_out_context_l2=[null,1e-2]",
                                    f"hydra.run.dir={tmp_path}/h"],
                          capture_output=True, text=True, env=env, cwd=tmp_path, timeout=300)
    assert held.returncode == 0, held.stderr[-2000:]
    report = (tmp_path / "h" / "held_out.md").read_text()
    assert "| one example at a time |" in report and report.count("(chosen)") == 1
    assert "test contexts, one at a time" in report and "validation:" in report
    # the grid: each L2 with the same context L2, and 1e-4 with 1e-2 (above it) too
    assert report.count("validation contexts, one at a time |") == 3
    assert "| 0.0001 | 0.01" in report
    # the test contexts' verdicts carry their paired test over the held-out examples
    assert report.count("paired Wilcoxon over the") + report.count("equal on every") == 2


def test_a_large_context_l2_makes_the_model_ignore_the_context(small_data):
    model, _ = train(FactorGraph(small_data.spec), small_data,
                     {"optimizer": "newton", "dtype": "float64", "l2": 1e-3,
                      "context_l2": 1e7})
    with torch.no_grad():
        odds = model.log_odds(small_data.contexts.double())
    assert (odds - odds[:1]).abs().max() < 1e-3  # one answer for every context
    free, _ = train(FactorGraph(small_data.spec), small_data,
                    {"optimizer": "newton", "dtype": "float64", "l2": 1e-3})
    with torch.no_grad():
        assert (free.log_odds(small_data.contexts.double()) - odds).abs().max() > 0.1


@pytest.mark.parametrize("optimizer,context_l2", [("newton", None), ("lbfgs", None),
                                                  ("newton", 1e-1)])
def test_the_optimum_is_the_one_scikit_learn_finds(optimizer, context_l2):
    """The objective is 48 independent L2-regularized logistic regressions (one per
    parameter, rows = context x level, features = value features x context features):
    scikit-learn's LogisticRegression on those product features gives the same weights'
    probabilities, and the trainer's gradient test certifies it is at the optimum. With
    ``context_l2`` the context features' weights pay that penalty instead: scikit-learn's
    single penalty then sees the context features scaled by sqrt(l2 / context_l2)."""
    from sklearn.linear_model import LogisticRegression

    spec = FeatureSpec(TINY)
    data = LabelledSet.from_library(synthetic_library(10, seed=3), spec, Discretization(4))
    l2 = 1e-3
    model, metrics = train(FactorGraph(spec), data, {"optimizer": optimizer, "lr": 1.0,
                                                     "dtype": "float64", "l2": l2,
                                                     "context_l2": context_l2,
                                                     "epochs": 2000, "grad_tol": 1e-9})
    assert metrics["converged"] and metrics["gap_bound"] < 1e-12
    g = model._active_values  # 48 x L x V'
    scale = torch.ones(data.contexts.shape[1], dtype=torch.float64)
    if context_l2:
        scale[:] = (l2 / context_l2) ** 0.5
        scale[spec.context_groups()["behavior"]] = 1.0
    x = data.contexts.double() * scale  # contexts x C, as scikit-learn sees them
    total = float(data.weight.sum())
    with torch.no_grad():
        ours = model.log_p_true(data.contexts.double()).exp()  # contexts x 48 x L
    for p in range(48):
        rows = data.parameter == p
        features = (g[p, data.level[rows]][:, :, None] * x[data.context[rows]][:, None, :])
        sk = LogisticRegression(C=2.0 / (total * l2), fit_intercept=False, tol=1e-12,
                                max_iter=10_000)
        sk.fit(features.flatten(1).numpy(), data.label[rows].numpy(),
               sample_weight=data.weight[rows].double().numpy())
        theirs = sk.predict_proba(features.flatten(1).numpy())[:, 1]
        mine = ours[data.context[rows], p, data.level[rows]].numpy()
        assert abs(mine - theirs).max() < 1e-5, p
    if optimizer == "newton":  # Newton's iterations are few; L-BFGS needs hundreds
        assert metrics["epochs"] < 30


def test_newton_refuses_what_it_cannot_solve(monkeypatch):
    import dcgait.training as training

    spec = FeatureSpec(TINY)
    data = LabelledSet.from_library(synthetic_library(10, seed=3), spec, Discretization(4))
    with pytest.raises(ValueError, match="newton needs train.l2 > 0"):
        train(FactorGraph(spec), data, {"optimizer": "newton", "l2": 0.0})
    monkeypatch.setattr(training, "NEWTON_MAX_ROWS", 8)
    with pytest.raises(ValueError, match="more than the 8 it solves for; use "
                                         "train.optimizer=lbfgs"):
        train(FactorGraph(spec), data, {"optimizer": "newton"})


def test_the_model_and_its_search_load_neither_the_simulator_nor_the_ga():
    # a fresh interpreter: this one has long imported everything
    code = ("import sys, dcgait.factor_graph, dcgait.search, dcgait.export; "
            "print(sorted(m for m in ('pybullet', 'dcgait.ga', 'dcgait.evaluators', "
            "'dcgait.plans', 'dcgait.verify', 'dcgait.studies.paper') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=Path(__file__).resolve().parent.parent)
    assert out.stdout.strip() == "[]"


# -- damage features ----------------------------------------------------------------------


def test_a_model_with_damage_features_learns_how_damage_changes_the_gait(damage_model):
    model, discretization = damage_model, damage_model.discretization
    robot = NORMAL.with_faults(["RM.femur:locked:0.6"], "hurt")
    params, _ = query_beams(model, robot, 0.02)
    intact, _ = query_beams(model, robot.intact, 0.02)
    levels, intact_levels = discretization.to_levels(params[0]), discretization.to_levels(
        intact[0])
    assert int(levels[8 * 4]) == 18  # RM's amplitude follows the damage rule
    assert int(intact_levels[8 * 4]) == int(synthetic_levels(NORMAL.lengths(), 0.02)[32])
    # the other legs are unchanged
    same = [j for j in range(48) if j != 32]
    assert torch.equal(levels[same], intact_levels[same])
