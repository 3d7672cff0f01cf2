"""The gait-mode model: exact mixture beams, fitting its data, training, files."""

from __future__ import annotations

import itertools
from dataclasses import replace

import pytest
import torch
import yaml
from conftest import ROOT, synthetic_library

from dcgait.baselines import context_key
from dcgait.features import FeatureSpec
from dcgait.gait_modes import (
    GaitModes,
    ModesConfig,
    fit_modes,
    is_modes_file,
    load_modes,
    mixture_beams,
    save_modes,
)
from dcgait.library import BehaviorLibrary
from dcgait.search import beam_search

SPEC = FeatureSpec(yaml.safe_load((ROOT / "dcgait/conf/features/paper.yaml").read_text()))
QUICK = ModesConfig(epochs=150)


def one_per_context(library) -> list:
    seen, out = set(), []
    for ex in library:
        if context_key(ex) not in seen:
            seen.add(context_key(ex))
            out.append(ex)
    return out


@pytest.mark.parametrize("seed", range(5))
def test_mixture_beams_are_the_brute_force_best(seed):
    g = torch.Generator().manual_seed(seed)
    modes, params, levels, width = 3, 3, 4, 7
    tables = torch.randn(modes, params, levels, generator=g, dtype=torch.float64)
    mode_scores = torch.randn(modes, generator=g, dtype=torch.float64)
    got_modes, got_levels, got = mixture_beams(mode_scores, *beam_search(tables, width), width)
    every = sorted(((float(mode_scores[m] + sum(tables[m, p, lv[p]] for p in range(params))),
                     m, lv) for m in range(modes)
                    for lv in itertools.product(range(levels), repeat=params)), reverse=True)
    assert torch.allclose(got, torch.tensor([s for s, _, _ in every[:width]],
                                            dtype=torch.float64), atol=1e-12)
    for m, lv, score in zip(got_modes, got_levels, got, strict=True):
        assert float(mode_scores[m] + tables[m, torch.arange(params), lv].sum()) == \
            pytest.approx(float(score), abs=1e-12)


def test_first_beam_is_each_contexts_own_gait_exactly():
    examples = one_per_context(BehaviorLibrary.load())
    model = fit_modes(examples, SPEC, QUICK)
    for ex in examples:
        levels, params, log_p = model.beams(ex.morphology, ex.obstacle_height, width=8)
        assert torch.equal(params[0], ex.params_tensor()), ex.id
        assert torch.equal(levels[0], model.discretization.to_levels(ex.params_tensor()))
        assert bool((log_p[:-1] >= log_p[1:]).all()) and float(log_p[0]) < 0


def test_the_better_rewarded_gait_of_a_context_comes_first():
    library = synthetic_library(6, seed=3)
    first = list(library)[0]
    twin = replace(first, id="twin", params=tuple(torch.tensor(first.params).flip(0).tolist()),
                   reward=first.reward + 0.05)
    model = fit_modes([*library, twin], SPEC, QUICK)
    _, params, _ = model.beams(first.morphology, first.obstacle_height, width=2)
    assert torch.equal(params[0], twin.params_tensor())
    assert torch.equal(params[1], first.params_tensor())


def test_beams_differ_from_the_mode_only_where_it_pays():
    examples = one_per_context(BehaviorLibrary.load())[:3]
    tight = fit_modes(examples, SPEC, replace(QUICK, spread=50.0))
    loose = fit_modes(examples, SPEC, replace(QUICK, spread=0.01))
    ex = examples[0]
    _, tight_params, _ = tight.beams(ex.morphology, ex.obstacle_height, width=3)
    levels, _, _ = loose.beams(ex.morphology, ex.obstacle_height, width=3)
    # a costly spread: the beams are whole library gaits; a cheap one: variants of the first
    gaits = torch.stack([e.params_tensor() for e in examples])
    assert all(bool((gaits == p).all(1).any()) for p in tight_params)
    assert int((levels[1] != levels[0]).sum()) == 1


def test_candidates_draw_after_the_beams_reproducibly():
    examples = one_per_context(BehaviorLibrary.load())
    model = fit_modes(examples, SPEC, QUICK)
    ex = examples[1]
    a = model.candidates(ex.morphology, ex.obstacle_height, width=4, n=10,
                         generator=torch.Generator().manual_seed(5))
    b = model.candidates(ex.morphology, ex.obstacle_height, width=4, n=10,
                         generator=torch.Generator().manual_seed(5))
    beams = model.beams(ex.morphology, ex.obstacle_height, width=4)
    assert a[0].shape == (10, 48) and all(torch.equal(x, y) for x, y in zip(a, b, strict=True))
    assert torch.equal(a[1][:4], beams[1]) and bool((a[2] <= 0).all())


def test_training_is_seeded_and_logged(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    library = synthetic_library(10, seed=1)
    one = fit_modes(library, SPEC, QUICK, log_dir=tmp_path)
    two = fit_modes(library, SPEC, QUICK)
    assert torch.equal(one.U, two.U) and torch.equal(one.b, two.b)
    events = EventAccumulator(str(tmp_path))
    events.Reload()
    losses = [e.value for e in events.Scalars("modes/loss")]
    assert len(losses) >= 2 and losses[-1] < losses[0]
    assert events.Scalars("modes/top1")[-1].value > 0.5


def test_a_saved_model_answers_the_same(tmp_path):
    library = synthetic_library(8, seed=2)
    model = fit_modes(library, SPEC, QUICK)
    path = save_modes(tmp_path / "modes.pt", model, {"seed": 0})
    again, record = load_modes(path)
    ex = list(library)[3]
    for x, y in zip(model.beams(ex.morphology, ex.obstacle_height),
                    again.beams(ex.morphology, ex.obstacle_height), strict=True):
        assert torch.equal(x, y)
    assert record == {"seed": 0} and again.ids == model.ids and is_modes_file(path)


def test_bad_files_and_settings_are_one_line(tmp_path):
    with pytest.raises(ValueError, match="no such file"):
        load_modes(tmp_path / "missing.pt")
    (tmp_path / "junk.pt").write_text("not torch")
    with pytest.raises(ValueError, match="not a readable torch checkpoint"):
        load_modes(tmp_path / "junk.pt")
    torch.save({"format": "other"}, tmp_path / "other.pt")
    with pytest.raises(ValueError, match="not a dcgait gait-modes file"):
        load_modes(tmp_path / "other.pt")
    assert not is_modes_file(tmp_path / "junk.pt")
    with pytest.raises(ValueError, match=r"model.spread=-1.0: need a finite number > 0"):
        ModesConfig(spread=-1.0)
    with pytest.raises(ValueError, match=r"unknown key\(s\) \['sprad'\]"):
        ModesConfig.from_mapping({"kind": "modes", "sprad": 1.0})
    with pytest.raises(ValueError, match="no examples"):
        fit_modes([], SPEC)
    with pytest.raises(ValueError, match="gaits: shape"):
        GaitModes(SPEC, torch.zeros(2, 47, dtype=torch.float64), ["a", "b"])


def test_the_shipped_model_is_its_config_trained_on_the_shipped_library():
    import os
    import subprocess
    import sys

    from dcgait.registry import DEFAULT_MODES, stale

    shipped, record = load_modes(DEFAULT_MODES)
    assert stale(DEFAULT_MODES, expect_shipped=False) is None
    # retrained on the kernels it was trained on (a record without the key: AVX2, those of
    # the shipped models), in a process of its own: torch reads them when it starts
    kernels = record.get("cpu_capability", "AVX2").lower()
    code = (
        "import sys, torch\n"
        "from dcgait.features import FeatureSpec\n"
        "from dcgait.gait_modes import ModesConfig, fit_modes, load_modes\n"
        "from dcgait.library import BehaviorLibrary\n"
        "from dcgait.registry import DEFAULT_MODES\n"
        "shipped, record = load_modes(DEFAULT_MODES)\n"
        "torch.set_num_threads(record['config']['torch_threads'])  # as dcgait train ran\n"
        "again = fit_modes(BehaviorLibrary.load(),\n"
        "                  FeatureSpec.from_dict(record['config']['features']),\n"
        "                  ModesConfig.from_mapping({**record['config']['model'],\n"
        "                                            'seed': record['config']['seed']}))\n"
        "print(torch.backends.cpu.get_cpu_capability(), torch.equal(again.U, shipped.U)\n"
        "      and torch.equal(again.b, shipped.b))\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env={**os.environ, "ATEN_CPU_CAPABILITY": kernels}, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    ran, same = done.stdout.split()
    assert ran.lower() == kernels and same == "True"
