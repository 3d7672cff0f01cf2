"""Tests of dcgait.export and dcgait.robot_inference: the robot's artifacts and modules against
the in-process Python model."""

from __future__ import annotations

import copy
import doctest
import json
import os
import subprocess
import sys
import textwrap
import warnings
from pathlib import Path

import pytest
import torch
import yaml
from conftest import (
    ISOLATED,
    NORMAL,
    ROOT,
    SMALL_DAMAGE,
    TORCH_SITE,
    _damaged_library,
    synthetic_library,
)

from dcgait import export, robot_inference
from dcgait.cpg import CPG, tripod_params
from dcgait.export import export_program, export_torchscript, query_beams
from dcgait.factor_graph import CheckpointError, FactorGraph, load_checkpoint, save_checkpoint
from dcgait.features import Discretization, FeatureSpec
from dcgait.gait_modes import GaitModes, ModesConfig, fit_modes, save_modes
from dcgait.library import BehaviorLibrary
from dcgait.provenance import file_sha256
from dcgait.registry import DEFAULT_MODEL
from dcgait.robot import PRESETS
from dcgait.robot_inference import ContextScorer, LookupScorer, ModesInference, RobotInference
from dcgait.search import BeamSearch, beam_search
from dcgait.training import LabelledSet, train

PAPER = yaml.safe_load((ROOT / "dcgait" / "conf" / "features" / "paper.yaml").read_text())
SMALL = yaml.safe_load((ROOT / "dcgait" / "conf" / "features" / "small.yaml").read_text())
DTYPES = [torch.float32, torch.float64]
CONTEXTS = [(robot, height) for robot in ("normal", "tall", "asymmetric")
            for height in (0.0, 0.02, 0.05)]
#: What the GA ran with, as train.py stores it: non-default, so the export must read it.
LIBRARY_PROVENANCE = {"config": {"cpg": {"omega": 5.0, "gamma": 2.5, "lam": 0.15, "n": 2,
                                         "saturation": 1.5, "cx": 0.0, "cy": 0.0},
                                 "sim": {"control_hz": 120}}}
#: The start of a robot's script: torch alone on the path (dcgait not importable), the
#: inputs and the inference module with its extra files loaded.
ROBOT_PRELUDE = textwrap.dedent(f"""
    import importlib.util, json, sys, warnings
    sys.path.append({TORCH_SITE!r})
    assert importlib.util.find_spec("dcgait") is None, "dcgait is importable"
    import torch
    warnings.simplefilter("ignore", DeprecationWarning)
    inputs = torch.load("inputs.pt")
    extra = dict.fromkeys(["feature_spec.json", "discretization.json", "provenance.json",
                           "context.md"], "")
    module = torch.jit.load("robot_inference.pt", _extra_files=extra)
    """)


def run_robot(script: str, cwd: Path) -> None:
    """Run a robot's script (after :data:`ROBOT_PRELUDE`; it defines ``cpg_extra``) in a
    fresh interpreter that has torch alone; it writes the modules' extra files to
    ``docs.json`` and checks that dcgait was never imported."""
    script += textwrap.dedent("""
        docs = {k: v.decode() for k, v in (extra | cpg_extra).items()}
        open("docs.json", "w").write(json.dumps(docs))
        assert not [m for m in sys.modules if m.startswith("dcgait")]
        """)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    run = subprocess.run(ISOLATED + [script], cwd=cwd, env=env, capture_output=True,
                         text=True, timeout=120)
    assert run.returncode == 0, run.stderr


def random_model(spec: FeatureSpec, dtype: torch.dtype, seed: int = 0) -> FactorGraph:
    """Weights of std 0.05: logits of order 1 (a level sums ~500 active weights), so the beams'
    log-likelihoods differ by far more than rounding and their order is well defined."""
    model = FactorGraph(spec, dtype=dtype)
    with torch.no_grad():
        model.W.normal_(std=0.05, generator=torch.Generator().manual_seed(seed))
    return model


@pytest.fixture(scope="module")
def trained(tmp_path_factory) -> Path:
    """A paper-spec checkpoint (2 x 180 x 48 x 132) trained briefly on a synthetic library."""
    spec = FeatureSpec(PAPER)
    data = LabelledSet.from_library(synthetic_library(12, seed=0), spec, Discretization())
    model, _ = train(FactorGraph(spec), data, {"epochs": 20, "lr": 0.05})
    path = tmp_path_factory.mktemp("trained") / "model.pt"
    return save_checkpoint(path, model, {"seed": 0, "library_provenance": LIBRARY_PROVENANCE})


@pytest.fixture(scope="module")
def artifacts(trained, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("artifacts")
    export_torchscript(trained, out / "robot_inference.pt", FeatureSpec(PAPER),
                       provenance={"run": "test"})
    export_program(trained, out / "scoring_program.pt2", FeatureSpec(PAPER))
    return out


@pytest.fixture(scope="module")
def small_checkpoint(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("small") / "model.pt"
    return save_checkpoint(path, random_model(FeatureSpec(SMALL), torch.float32), {})


def context_batch(dtype: torch.dtype = torch.float64) -> tuple[torch.Tensor, ...]:
    """:data:`CONTEXTS` as the module's inputs: ``9 x 6 x 3``, ``9``, ``9``."""
    lengths = torch.stack([PRESETS[robot].lengths(dtype) for robot, _ in CONTEXTS])
    heights = torch.tensor([h for _, h in CONTEXTS], dtype=dtype)
    return lengths, heights, torch.zeros(len(CONTEXTS), dtype=torch.long)


@torch.no_grad()
def python_log_p_true(model: FactorGraph) -> torch.Tensor:
    """``FactorGraph.log_p_true`` (float64) of :data:`CONTEXTS` from ``spec.context_features``;
    ``9 x 48 x 21``."""
    contexts = torch.stack([model.spec.context_features(PRESETS[robot], height, "walk")
                            for robot, height in CONTEXTS])
    return copy.deepcopy(model).to(torch.float64).log_p_true(contexts)


def assert_python_beams(actual: tuple[torch.Tensor, torch.Tensor], model: FactorGraph,
                        index: slice = slice(None), width: int = 8) -> None:
    """``actual`` (``B x R x 48`` values, ``B x R``) are the beams of ``CONTEXTS[index]`` by
    the Python pipeline: ``log_p_true``, ``search.beam_search``, ``Discretization``.

    Up to the order of beams whose log-likelihoods tie within rounding (a trained model's
    near-certain factors make deviations cost ~1e-15, which the artifact's float64 folding
    and the Python log-softmax round differently): log-likelihoods agree to 1e-6, each beam
    scores its log-likelihood under the Python table and is distinct, and every beam more than
    1e-9 from all others is the same parameter set.
    """
    table = python_log_p_true(model)[index]
    levels, expected_ll = beam_search(table, width)
    expected = Discretization().to_values(levels)
    params, log_likelihood = actual
    assert params.shape == expected.shape and params.dtype == torch.float64
    torch.testing.assert_close(log_likelihood, expected_ll, rtol=0, atol=1e-6)
    found = Discretization().to_levels(params)
    assert torch.equal(Discretization().to_values(found), params)  # values are level values
    rescored = table.gather(2, found.transpose(1, 2)).sum(1)
    torch.testing.assert_close(rescored, log_likelihood, rtol=0, atol=1e-6)
    assert all(len(set(map(tuple, rows.tolist()))) == len(rows) for rows in found)
    gaps = (log_likelihood.unsqueeze(-1) - log_likelihood.unsqueeze(-2)).abs()
    alone = (gaps + torch.eye(gaps.shape[-1]) * torch.inf).amin(-1) > 1e-9
    assert torch.equal(params[alone], expected[alone])


def script(module):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # TorchScript is deprecated
        return torch.jit.script(module)


def jit_load(path, extra_files=None):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        return torch.jit.load(str(path), _extra_files=extra_files or {})


def test_doctests():
    assert doctest.testmod(export).failed == 0
    results = doctest.testmod(robot_inference)
    assert results.failed == 0 and results.attempted > 0


@pytest.mark.parametrize("config", [PAPER, SMALL_DAMAGE], ids=["paper", "damage"])
def test_lookup_scorer_is_the_context_scorer(config):
    spec = FeatureSpec(config)
    dense = ContextScorer.from_model(random_model(spec, torch.float64, seed=3))
    lookup = script(LookupScorer(spec, dense.scorer))
    generator = torch.Generator().manual_seed(0)
    batch = 70  # two whole chunks of the batch's in-place log-sigmoid and a part
    lengths = 0.02 + 0.3 * torch.rand(batch, 6, 3, generator=generator, dtype=torch.float64)
    presets = torch.stack([p.lengths(torch.float64) for p in PRESETS.values()])
    lengths[:len(presets)] = presets
    heights = 0.1 * torch.rand(batch, generator=generator, dtype=torch.float64)
    # on and just beside every height threshold, where a test flips
    edges = torch.tensor(spec.obstacle_heights, dtype=torch.float64)
    edges = torch.cat([edges, edges - 1e-6, edges - 1.1e-6]).clamp(min=0.0)[:batch]
    heights[:len(edges)] = edges
    # and each link length on and beside its own thresholds, one leg per row
    for link, name in enumerate(("coxa", "femur", "tibia")):
        cuts = torch.tensor(spec.leg_thresholds.get(name, []), dtype=torch.float64)
        cuts = torch.cat([cuts, cuts - 1e-6, cuts - 1.1e-6])
        rows = torch.arange(len(cuts)) + 8 * link + len(presets)
        lengths[rows, rows % 6, link] = cuts
    behavior = torch.randint(len(spec.behaviors), (batch,), generator=generator)
    actuation = torch.stack([torch.stack([torch.ones(6, 3), torch.zeros(6, 3)], -1)] * batch)
    actuation = actuation.double()
    actuation[::3, 1, 1] = torch.tensor([0.0, 0.3], dtype=torch.float64)  # locked femur
    actuation[1::3, 2, 0, 0] = torch.rand(len(range(1, batch, 3)), generator=generator)  # weak
    for args in ((lengths, heights, behavior, actuation), (lengths, heights, behavior)):
        scores = lookup(*args)
        torch.testing.assert_close(scores, dense(*args), rtol=0, atol=1e-12)
        for b in range(0, batch, 5):  # one context at a time: the same sums, to the bit
            assert torch.equal(lookup(*(a[b:b + 1] for a in args)), scores[b:b + 1])
    assert lookup(lengths[:0], heights[:0], behavior[:0]).shape == (0, 48, spec.levels)


@pytest.mark.parametrize("weights", DTYPES)
@pytest.mark.parametrize("inputs", DTYPES)
def test_robot_inference_matches_the_python_model(weights, inputs):
    # Random weights of the paper's spec: every feature group matters, and ties are rare.
    model = random_model(FeatureSpec(PAPER), weights)
    module = RobotInference(model)
    with torch.no_grad():
        eager = module(*context_batch(inputs))
    assert eager[0].shape == (9, 8, 48) and eager[1].shape == (9, 8)
    assert eager[0].dtype == eager[1].dtype == torch.float64
    expected = beam_search(python_log_p_true(model), 8)
    # Well-separated beams: exactly the Python ones, in the same order.
    assert torch.equal(eager[0], Discretization().to_values(expected[0]))
    assert_python_beams(eager, model)
    assert_python_beams(script(module)(*context_batch(inputs)), model)
    assert model.W.dtype == weights  # folding in float64 left the caller's model alone


def test_trained_model_beams_are_the_python_beams(trained):
    model, _ = load_checkpoint(trained)
    module = RobotInference.from_checkpoint(trained, FeatureSpec(PAPER))
    assert_python_beams(module(*context_batch()), model)


def test_torchscript_artifact_runs_without_dcgait(trained, artifacts, tmp_path):
    model, _ = load_checkpoint(trained)
    cpg = CPG(**LIBRARY_PROVENANCE["config"]["cpg"])
    levels, _ = beam_search(python_log_p_true(model), 1)
    best = Discretization().to_values(levels[:, 0])
    params = torch.cat([best, tripod_params().unsqueeze(0)])  # 10 x 48
    torch.save({"contexts": context_batch(), "params": params}, tmp_path / "inputs.pt")
    for name in ("robot_inference.pt", "cpg.pt", "scoring_program.pt2"):
        (tmp_path / name).write_bytes((artifacts / name).read_bytes())
    robot = ROBOT_PRELUDE + textwrap.dedent("""
        beams = module(*inputs["contexts"])
        cpg_extra = {"cpg.json": "", "joint_targets.md": ""}
        cpg = torch.jit.load("cpg.pt", _extra_files=cpg_extra)
        x, y = cpg.integrate(inputs["params"], 120, 1.0 / 120)
        lengths, heights, behavior = (t[:2] for t in inputs["contexts"])
        nan = lengths.clone()
        nan[1, 4, 0] = float("nan")
        cases = {"negative": (-lengths, heights, behavior), "nan": (nan, heights, behavior),
                  "height": (lengths, heights + 5.0, behavior),
                  "nan height": (lengths, heights * float("nan"), behavior),
                  "behavior": (lengths, heights, behavior + 3),
                  "shape": (lengths[:, :5], heights, behavior),
                  "integer": (lengths.long(), heights, behavior),
                  "actuation": (lengths, heights, behavior, torch.full((2, 6, 3, 2), 2.0))}
        errors = {}
        for name, args in cases.items():
            try:
                module(*args)
                errors[name] = "accepted"
            except Exception as e:
                errors[name] = str(e).strip().splitlines()[-1]
        program = torch.export.load("scoring_program.pt2").module()
        torch.save({"beams": beams, "x": x, "y": y, "targets": cpg.joint_targets(x, y),
                    "log_p_true": program(*inputs["contexts"]),
                    "behaviors": module.behaviors, "width": module.beam_width,
                    "errors": errors,
                    "bounds": (module.min_length, module.max_length,
                               module.max_obstacle_height)}, "outputs.pt")
        """)
    run_robot(robot, tmp_path)
    out = torch.load(tmp_path / "outputs.pt")
    assert_python_beams(out["beams"], model)
    torch.testing.assert_close(out["log_p_true"], python_log_p_true(model), rtol=0, atol=1e-6)
    assert out["behaviors"] == ["walk"] and out["width"] == 8
    assert out["bounds"] == (0.005, 0.5, 0.1)
    prefix = "builtins.ValueError: "
    assert out["errors"] == {k: prefix + v for k, v in {
        "negative": "lengths[0, 0, 0] (LF coxa) = -0.05 is outside [0.005, 0.5] m",
        "nan": "lengths[1, 4, 0] (RM coxa) = nan is outside [0.005, 0.5] m",
        "height": "obstacle_height[0] = 5 is outside [0.0, 0.1] m",
        "nan height": "obstacle_height[0] = nan is outside [0.0, 0.1] m",
        "behavior": "behavior[0] = 3 is not an index into [walk]",
        "shape": "lengths: shape [2, 5, 3], expected B x 6 x 3 (legs LF..RB x coxa, femur, "
                 "tibia), metres",
        "integer": "lengths: an integer tensor, expected float64 or float32 metres",
        "actuation": "actuation[0, 0, 0, 0] (LF coxa torque fraction) = 2 is outside "
                     "[0.0, 1.0]"}.items()}
    x, y = cpg.integrate(params, 120, 1.0 / 120)
    assert torch.equal(out["x"], x) and torch.equal(out["y"], y)
    assert torch.equal(out["targets"], cpg.joint_targets(x, y))

    docs = json.loads((tmp_path / "docs.json").read_text())
    assert FeatureSpec.from_dict(json.loads(docs["feature_spec.json"])) == model.spec
    assert Discretization.from_dict(json.loads(docs["discretization.json"])).levels == 21
    provenance = json.loads(docs["provenance.json"])
    assert provenance["training"]["library_provenance"] == LIBRARY_PROVENANCE
    assert provenance["export"] == {"run": "test"} and provenance["beam_width"] == 8
    assert provenance["checkpoint"] == str(trained.resolve())
    assert "B x 8 x 48" in docs["context.md"] and "0 = walk" in docs["context.md"]
    constants = json.loads(docs["cpg.json"])
    assert constants["constants"] == LIBRARY_PROVENANCE["config"]["cpg"]
    assert constants["control_hz"] == 120 and "library config" in constants["source"]
    assert "nominal posture" in docs["joint_targets.md"]


def test_the_isolation_is_what_hides_dcgait(tmp_path):
    probe = "import importlib.util; print(importlib.util.find_spec('dcgait') is None)"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    plain = subprocess.run([sys.executable, "-c", probe], cwd=tmp_path, env=env,
                           capture_output=True, text=True, timeout=30)
    isolated = subprocess.run(ISOLATED + [probe], cwd=ROOT, env=env, capture_output=True,
                              text=True, timeout=30)
    # Even from the repository root with PYTHONPATH pointing at it.
    assert (plain.stdout.strip(), isolated.stdout.strip()) == ("False", "True")


def test_scripted_cpg_reproduces_the_python_cpg(artifacts):
    params = torch.cat([tripod_params().unsqueeze(0),
                        torch.rand(3, 48, generator=torch.Generator().manual_seed(0),
                                   dtype=torch.float64) * 2.5])
    scripted = jit_load(artifacts / "cpg.pt")
    cpg = CPG(**LIBRARY_PROVENANCE["config"]["cpg"])
    expected = cpg.integrate(params, 240, 1.0 / 120)
    actual = scripted.integrate(params, 240, 1.0 / 120)
    assert all(torch.equal(a, e) for a, e in zip(actual, expected, strict=True))
    assert torch.equal(scripted.joint_targets(*actual), cpg.joint_targets(*expected))


def test_cpg_constants_default_without_provenance(small_checkpoint, tmp_path):
    _, cpg_path = export_torchscript(small_checkpoint, tmp_path / "robot_inference.pt")
    extra = {"cpg.json": ""}
    jit_load(cpg_path, extra)
    doc = json.loads(extra["cpg.json"])
    assert doc["constants"]["omega"] == CPG().omega and "defaults" in doc["source"]


def test_export_program_loads_and_matches(trained, artifacts):
    model, _ = load_checkpoint(trained)
    program = torch.export.load(str(artifacts / "scoring_program.pt2")).module()
    lengths, heights, behaviors = context_batch()
    expected = python_log_p_true(model)
    torch.testing.assert_close(program(lengths, heights, behaviors), expected, rtol=0,
                               atol=1e-6)
    # The batch is dynamic; the beams of its output are the Python model's beams.
    single = program(lengths[4:5], heights[4:5], behaviors[4:5])
    torch.testing.assert_close(single, expected[4:5], rtol=0, atol=1e-6)
    levels, log_likelihood = BeamSearch(8)(program(lengths, heights, behaviors))
    assert_python_beams((Discretization().to_values(levels), log_likelihood), model)


def test_infer_beams_accepts_models_modules_and_checkpoints(trained, artifacts):
    model, _ = load_checkpoint(trained)
    scripted = jit_load(artifacts / "robot_inference.pt")
    for source in (trained, str(trained), model, RobotInference(model),
                   scripted):
        params, log_likelihood = query_beams(source, PRESETS["tall"], 0.02)
        assert params.shape == (8, 48) and log_likelihood.shape == (8,)
        assert_python_beams((params[None], log_likelihood[None]), model, slice(4, 5))
    lengths = PRESETS["asymmetric"].lengths().tolist()
    params, log_likelihood = query_beams(trained, lengths, 0.05, "walk", width=3)
    assert_python_beams((params[None], log_likelihood[None]), model, slice(8, 9), width=3)


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"morphology": torch.full((5, 3), 0.1)}, "lengths have shape (5, 3), expected 6 x 3"),
    ({"morphology": [[0.1, 0.1]] * 6}, "lengths have shape (6, 2)"),
    ({"morphology": "normal"}, "not a 6 x 3 array"),
    ({"morphology": [[0.001, 0.02, 0.12]] * 6}, "robot.coxa of leg LF: 0.001 m"),
    ({"obstacle_height": -0.01}, "obstacle_height=-0.01 is outside [0, 0.1] m"),
    ({"obstacle_height": 0.2}, "obstacle_height=0.2 is outside [0, 0.1] m"),
    ({"obstacle_height": float("nan")}, "obstacle_height=nan is outside"),
    ({"obstacle_height": "high"}, "obstacle_height='high' is not a number"),
    ({"behavior": "run"}, "behavior='run' is not one of ['walk']"),
    ({"width": 0}, "width must be a positive int"),
    ({"width": 4}, "searches width 8, not 4"),
])
def test_infer_beams_rejects_bad_input_in_one_line(kwargs, message):
    module = RobotInference(FactorGraph(FeatureSpec(SMALL)))
    args = {"morphology": PRESETS["normal"], "obstacle_height": 0.02} | kwargs
    with pytest.raises(ValueError) as error:
        query_beams(module, **args)
    assert message in str(error.value) and "\n" not in str(error.value)


def test_export_rejects_other_features_and_missing_checkpoints(small_checkpoint, tmp_path):
    out = tmp_path / "out" / "robot_inference.pt"
    with pytest.raises(CheckpointError, match="features differ") as error:
        export_torchscript(small_checkpoint, out, FeatureSpec(PAPER))
    assert "\n" not in str(error.value)
    with pytest.raises(CheckpointError, match="no such file"):
        export_torchscript(tmp_path / "missing.pt", out)
    with pytest.raises(CheckpointError, match="features differ"):
        export_program(small_checkpoint, tmp_path / "out" / "p.pt2", FeatureSpec(PAPER))
    assert not out.parent.exists() or not list(out.parent.iterdir())


def test_a_failed_save_keeps_the_previous_artifact(small_checkpoint, tmp_path, monkeypatch):
    out = tmp_path / "robot_inference.pt"
    export_torchscript(small_checkpoint, out)
    before = out.read_bytes()

    def broken_save(module, f, _extra_files=None):
        f.write(b"partial")
        raise OSError("disk full")

    monkeypatch.setattr(torch.jit, "save", broken_save)
    with pytest.raises(OSError, match="disk full"):
        export_torchscript(small_checkpoint, out)
    assert out.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cpg.pt", "robot_inference.pt"]


def test_export_script_writes_artifacts_and_fails_in_one_line(small_checkpoint, tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    script = [sys.executable, "-m", "dcgait.jobs.export", "features=small"]
    ok = subprocess.run(script + [f"checkpoint={small_checkpoint}",
                                  f"hydra.run.dir={tmp_path / 'run'}"],
                        capture_output=True, text=True, env=env, cwd=tmp_path, timeout=120)
    assert ok.returncode == 0, ok.stderr
    names = {"robot_inference.pt", "cpg.pt", "scoring_program.pt2"}
    assert names <= {p.name for p in (tmp_path / "run").iterdir()}
    extra = {"provenance.json": ""}
    jit_load(tmp_path / "run" / "robot_inference.pt", extra)
    assert json.loads(extra["provenance.json"])["export"]["config"]["beam_width"] == 8
    bad = subprocess.run(script + [f"checkpoint={tmp_path / 'none.pt'}",
                                   f"hydra.run.dir={tmp_path / 'bad'}"],
                         capture_output=True, text=True, env=env, cwd=tmp_path, timeout=120)
    assert bad.returncode == 2
    assert bad.stderr.strip().startswith("error: checkpoint") and "\n" not in bad.stderr.strip()


# -- damage -------------------------------------------------------------------------------


def test_the_robot_module_takes_the_damage_in_a_fresh_process(damage_model, tmp_path):
    model = damage_model
    checkpoint = save_checkpoint(tmp_path / "model.pt", damage_model, {"t": 1})
    out, _ = export_torchscript(checkpoint, tmp_path / "robot_inference.pt")
    robot = NORMAL.with_faults(["RM.femur:locked:0.6"], "hurt")
    expected = query_beams(RobotInference(model), robot, 0.02)[0]
    torch.save({"lengths": robot.lengths()[None], "height": torch.tensor([0.02]),
                "actuation": robot.actuation()[None]}, tmp_path / "inputs.pt")
    code = textwrap.dedent(f"""
        import sys, warnings
        sys.path.append({TORCH_SITE!r})
        import torch
        warnings.simplefilter("ignore", DeprecationWarning)
        assert "dcgait" not in sys.modules
        x = torch.load("inputs.pt")
        module = torch.jit.load("robot_inference.pt")
        behavior = torch.zeros(1, dtype=torch.long)
        damaged = module(x["lengths"], x["height"], behavior, x["actuation"])[0]
        intact = module(x["lengths"], x["height"], behavior)[0]
        torch.save({{"damaged": damaged, "intact": intact}}, "outputs.pt")
        """)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    run = subprocess.run(ISOLATED + [code], cwd=tmp_path, env=env, capture_output=True,
                         text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    got = torch.load(tmp_path / "outputs.pt")
    assert torch.equal(got["damaged"][0], expected)
    assert not torch.equal(got["damaged"], got["intact"])


# -- gait modes ---------------------------------------------------------------------------

#: A short fit: what these tests check is the module against the model, whatever its weights.
MODES_CONFIG = ModesConfig(epochs=100)


@pytest.fixture(scope="module")
def shipped_modes() -> tuple[GaitModes, BehaviorLibrary]:
    """Gait modes of the shipped library on the shipped model's features (27 modes)."""
    library = BehaviorLibrary.load()
    spec = load_checkpoint(DEFAULT_MODEL)[0].spec
    return fit_modes(library, spec, MODES_CONFIG), library


@pytest.fixture(scope="module")
def damage_modes() -> tuple[GaitModes, BehaviorLibrary]:
    """Gait modes of features that see damage, on intact and damaged synthetic robots."""
    library = _damaged_library()
    return fit_modes(library, FeatureSpec(SMALL_DAMAGE), ModesConfig(epochs=60)), library


@pytest.fixture(scope="module")
def modes_file(shipped_modes, tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("modes") / "modes.pt"
    return save_modes(path, shipped_modes[0], {"seed": 0,
                                               "library_provenance": LIBRARY_PROVENANCE})


def library_inputs(model: GaitModes, library: BehaviorLibrary) -> tuple[torch.Tensor, ...]:
    """Every example's context as the module's inputs, with its robot's actuation."""
    examples = list(library)
    return (torch.stack([ex.morphology.lengths() for ex in examples]),
            torch.tensor([ex.obstacle_height for ex in examples], dtype=torch.float64),
            torch.tensor([model.spec.behaviors.index(ex.behavior) for ex in examples]),
            torch.stack([ex.morphology.actuation() for ex in examples]))


def python_modes_beams(model: GaitModes, library: BehaviorLibrary,
                       ) -> tuple[torch.Tensor, torch.Tensor]:
    """``GaitModes.beams`` of every example's context: ``B x 8 x 48`` and ``B x 8``."""
    beams = [model.beams(ex.morphology, ex.obstacle_height, ex.behavior) for ex in library]
    return (torch.stack([params for _, params, _ in beams]),
            torch.stack([log_p for _, _, log_p in beams]))


def assert_modes_beams(actual, expected) -> None:
    """The same parameter sets in the same order, log-likelihoods to rounding."""
    assert actual[0].dtype == actual[1].dtype == torch.float64
    assert torch.equal(actual[0], expected[0])
    torch.testing.assert_close(actual[1], expected[1], rtol=0, atol=1e-12)


@pytest.mark.parametrize("which", ["shipped", "damage"])
def test_modes_inference_is_the_gait_modes_beams(which, shipped_modes, damage_modes):
    # Exact ties too: every mode's variants tie, and the damaged library's gaits of one
    # context (all rewarded 0) are modes of equal weights.
    model, library = {"shipped": shipped_modes, "damage": damage_modes}[which]
    module = ModesInference(model)
    expected = python_modes_beams(model, library)
    inputs = library_inputs(model, library)
    # Beam 0 of every context is a mode's own gait, to the bit (its factors cost nothing).
    assert all((model.gaits == best).all(1).any() for best in expected[0][:, 0])
    for candidate in (module, script(module)):
        with torch.no_grad():
            assert_modes_beams(candidate(*inputs), expected)
            for b in range(len(library)):  # one context: GaitModes.query's ops, to the bit
                single = candidate(*(t[b:b + 1] for t in inputs))
                assert_modes_beams(single, (expected[0][b:b + 1], expected[1][b:b + 1]))
    if which == "damage":
        # the actuation is an input: without it the damaged robots' beams change
        intact = module(*inputs[:3])
        assert not torch.equal(intact[0], expected[0])
    assert module(*(t[:0] for t in inputs))[0].shape == (0, 8, 48)


def test_modes_inference_rejects_bad_input_as_robot_inference(shipped_modes):
    model, _ = shipped_modes
    modes, factor_graph = ModesInference(model), RobotInference(FactorGraph(model.spec))
    for name in ("behaviors", "param_names", "max_obstacle_height", "min_length", "max_length",
                 "leg_names", "link_names", "beam_width"):
        assert getattr(modes, name) == getattr(factor_graph, name), name
    for name in ("joint_limits", "actuation_low", "actuation_high"):
        assert torch.equal(getattr(modes, name), getattr(factor_graph, name)), name
    lengths, heights, behavior = (t[:2] for t in context_batch())
    nan = lengths.clone()
    nan[1, 4, 0] = float("nan")
    weak = torch.stack([torch.ones(2, 6, 3), torch.zeros(2, 6, 3)], -1).double()
    weak[1, 2, 1, 1] = -3.0
    cases = [(-lengths, heights, behavior), (nan, heights, behavior),
             (lengths, heights + 5.0, behavior), (lengths, heights * float("nan"), behavior),
             (lengths, heights, behavior + 3), (lengths[:, :5], heights, behavior),
             (lengths.long(), heights, behavior), (lengths, heights.long(), behavior),
             (lengths, heights, behavior.double()), (lengths, heights[:1], behavior),
             (lengths, heights, behavior, torch.full((2, 6, 3, 2), 2.0)),
             (lengths, heights, behavior, weak), (lengths, heights, behavior, weak[:1])]

    def message(module, args) -> str:
        with pytest.raises(Exception) as error:  # noqa: PT011 (TorchScript's own type)
            module(*args)
        return str(error.value).strip().splitlines()[-1]

    # Scripted against scripted: TorchScript prints a list of names without quotes.
    scripted, scripted_factor_graph = script(modes), script(factor_graph)
    for args in cases:
        with pytest.raises(ValueError) as error:
            modes(*args)
        expected = str(error.value)
        assert "\n" not in expected
        assert message(factor_graph, args) == expected
        assert message(scripted, args).startswith("builtins.ValueError: ")
        assert message(scripted, args) == message(scripted_factor_graph, args)


def test_modes_export_runs_without_dcgait(shipped_modes, modes_file, tmp_path):
    model, library = shipped_modes
    out, cpg_path = export_torchscript(modes_file, tmp_path / "robot_inference.pt",
                                       model.spec, provenance={"run": "test"})
    assert cpg_path == tmp_path / "cpg.pt" and cpg_path.is_file()
    inputs = library_inputs(model, library)
    torch.save({"contexts": inputs}, tmp_path / "inputs.pt")
    robot = ROBOT_PRELUDE + textwrap.dedent("""
        cpg_extra = {"cpg.json": ""}
        torch.jit.load("cpg.pt", _extra_files=cpg_extra)
        beams = module(*inputs["contexts"])
        try:
            module(-inputs["contexts"][0], *inputs["contexts"][1:])
            error = "accepted"
        except Exception as e:
            error = str(e).strip().splitlines()[-1]
        torch.save({"beams": beams, "error": error, "width": module.beam_width}, "outputs.pt")
        """)
    run_robot(robot, tmp_path)
    got = torch.load(tmp_path / "outputs.pt")
    assert_modes_beams(got["beams"], python_modes_beams(model, library))
    assert got["width"] == 8
    assert got["error"] == ("builtins.ValueError: lengths[0, 0, 0] (LF coxa) = -0.05 is "
                            "outside [0.005, 0.5] m")
    docs = json.loads((tmp_path / "docs.json").read_text())
    assert FeatureSpec.from_dict(json.loads(docs["feature_spec.json"])) == model.spec
    provenance = json.loads(docs["provenance.json"])
    assert provenance["model"] == "gait_modes" and provenance["export"] == {"run": "test"}
    assert provenance["checkpoint"] == str(modes_file.resolve())
    assert provenance["checkpoint_sha256"] == file_sha256(modes_file)
    assert provenance["training"]["library_provenance"] == LIBRARY_PROVENANCE
    assert "gait-mode model" in docs["context.md"] and "B x 8 x 48" in docs["context.md"]
    # the CPG the library's gaits were learned with, from the modes file's provenance
    assert json.loads(docs["cpg.json"])["constants"] == LIBRARY_PROVENANCE["config"]["cpg"]


def test_query_beams_accepts_gait_modes(shipped_modes, modes_file, tmp_path):
    model, _ = shipped_modes
    out, _ = export_torchscript(modes_file, tmp_path / "robot_inference.pt")
    expected = model.beams(PRESETS["tall"], 0.02)
    for source in (model, modes_file, str(modes_file), ModesInference(model), jit_load(out)):
        params, log_likelihood = query_beams(source, PRESETS["tall"], 0.02)
        assert torch.equal(params, expected[1])
        torch.testing.assert_close(log_likelihood, expected[2], rtol=0, atol=1e-12)
    params, _ = query_beams(modes_file, PRESETS["tall"], 0.02, width=3)
    assert torch.equal(params, model.beams(PRESETS["tall"], 0.02, width=3)[1])


def test_modes_export_errors_are_one_line(modes_file, tmp_path):
    with pytest.raises(CheckpointError, match="features differ") as error:
        export_torchscript(modes_file, tmp_path / "robot_inference.pt", FeatureSpec(SMALL))
    assert "\n" not in str(error.value) and str(error.value).startswith("gait-modes model")
    with pytest.raises(CheckpointError, match="no per-parameter scoring program") as error:
        export_program(modes_file, tmp_path / "scoring_program.pt2")
    assert "\n" not in str(error.value)
    with pytest.raises(CheckpointError, match="features differ"):
        ModesInference.from_checkpoint(modes_file, FeatureSpec(SMALL))
    assert not list(tmp_path.iterdir())
