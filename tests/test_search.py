"""Tests of dcgait.search: exact beam search against enumeration, and informed sampling."""

from __future__ import annotations

import doctest
import itertools
import math
import warnings

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from dcgait import search
from dcgait.search import BeamSearch, beam_search, sample

DTYPES = [torch.float32, torch.float64]
NEG_INF = -math.inf

# Small integers make ties common and every sum exact in float32 and float64, so results can be
# compared to enumeration with ==, ties included.
TIED_VALUES = st.sampled_from([-4.0, -3.0, -2.0, -1.0, 0.0, 1.0, NEG_INF])


def _ranks(table: list[list[float]]) -> list[dict[int, int]]:
    """Per parameter, level -> rank by (higher value, lower level)."""
    return [
        {level: rank for rank, level in enumerate(sorted(range(len(row)), key=lambda i: -row[i]))}
        for row in table
    ]


def _key(table, ranks, levels) -> tuple[float, tuple[int, ...]]:
    """The documented total order: higher log-likelihood, then smaller rank vector."""
    score = sum(table[p][level] for p, level in enumerate(levels))
    return -score, tuple(ranks[p][level] for p, level in enumerate(levels))


def brute_force(table: list[list[float]], width: int) -> list[tuple[float, tuple[int, ...]]]:
    """The first ``width`` (log-likelihood, levels) of all ``L ** P`` assignments."""
    ranks = _ranks(table)
    every = itertools.product(range(len(table[0])), repeat=len(table))
    best = sorted(every, key=lambda levels: _key(table, ranks, levels))[:width]
    return [(-_key(table, ranks, levels)[0], levels) for levels in best]


def sequential(table: list[list[float]], width: int) -> list[tuple[float, tuple[int, ...]]]:
    """Left-to-right beam search in Python; exact for independent factors (prefix pruning)."""
    ranks = _ranks(table)
    beam: list[tuple[int, ...]] = [()]
    for p in range(len(table)):
        grown = [levels + (level,) for levels in beam for level in range(len(table[p]))]
        prefix = table[: p + 1]
        beam = sorted(grown, key=lambda levels: _key(prefix, ranks, levels))[:width]
    return [(-_key(table, ranks, levels)[0], levels) for levels in beam]


def assert_matches(log_p_true: torch.Tensor, width: int, reference) -> None:
    """Exact agreement with a reference top-k, and self-consistency of the rows."""
    levels, log_likelihood = beam_search(log_p_true, width)
    expected = reference(log_p_true.tolist(), width)
    num_params = log_p_true.shape[0]
    assert levels.dtype == torch.long and log_likelihood.dtype == log_p_true.dtype
    assert levels.shape == (len(expected), num_params)
    assert log_likelihood.shape == (len(expected),)
    # The score multiset, in order, is exact.
    assert log_likelihood.tolist() == [score for score, _ in expected]
    # Each row is a real assignment whose recomputed score is the one reported.
    recomputed = log_p_true.gather(1, levels.T).double().sum(0)
    assert recomputed.tolist() == log_likelihood.double().tolist()
    assert len(set(map(tuple, levels.tolist()))) == len(expected)
    # Rows of finite log-likelihood are exactly the reference's, ties in the documented order.
    finite = [list(row) for score, row in expected if score > NEG_INF]
    assert levels.tolist()[: len(finite)] == finite


@st.composite
def tables(draw, max_params: int, max_levels: int, values=TIED_VALUES, min_params: int = 1):
    num_params = draw(st.integers(min_params, max_params))
    num_levels = draw(st.integers(1, max_levels))
    size = num_params * num_levels
    flat = draw(st.lists(values, min_size=size, max_size=size))
    dtype = draw(st.sampled_from(DTYPES))
    return torch.tensor(flat, dtype=dtype).view(num_params, num_levels)


@settings(max_examples=300, deadline=None)
@given(log_p_true=tables(max_params=5, max_levels=4), width=st.integers(1, 10))
def test_matches_brute_force(log_p_true, width):
    assert_matches(log_p_true, width, brute_force)


@settings(max_examples=100, deadline=None)
@given(log_p_true=tables(max_params=16, max_levels=5, min_params=6), width=st.integers(1, 10))
def test_matches_sequential_reference_with_many_parameters(log_p_true, width):
    # Spaces too large to enumerate; here the parameter pruning (P > width) does most work.
    assert_matches(log_p_true, width, sequential)


@settings(max_examples=100, deadline=None)
@given(
    log_p_true=tables(
        max_params=5,
        max_levels=4,
        # About one value in 25 is impossible.
        values=st.floats(-20.0, 5.0, width=32).map(lambda value: NEG_INF if value < -19 else value),
    ),
    width=st.integers(1, 10),
)
def test_real_valued_tables_match_brute_force_up_to_rounding(log_p_true, width):
    levels, log_likelihood = beam_search(log_p_true, width)
    expected = brute_force(log_p_true.double().tolist(), width)
    expected_scores = torch.tensor([score for score, _ in expected], dtype=torch.float64)
    torch.testing.assert_close(log_likelihood.double(), expected_scores, rtol=1e-5, atol=1e-4)
    recomputed = log_p_true.gather(1, levels.T).sum(0)
    torch.testing.assert_close(recomputed, log_likelihood, rtol=1e-5, atol=1e-4)
    assert len(set(map(tuple, levels.tolist()))) == len(expected)
    assert bool((log_likelihood[:-1] >= log_likelihood[1:]).all())


def test_fewer_assignments_than_width_returns_all():
    log_p_true = torch.tensor([[0.0, -1.0], [-2.0, -3.0]])
    levels, log_likelihood = beam_search(log_p_true, width=10)
    # (0, 1) and (1, 0) tie at -3; (0, 1) keeps parameter 0 at its argmax.
    assert levels.tolist() == [[0, 0], [0, 1], [1, 0], [1, 1]]
    assert log_likelihood.tolist() == [-2.0, -3.0, -3.0, -4.0]


def test_ties_keep_earlier_parameters_at_better_ranks():
    # (0, 0) and (1, 1) both score -1; (1, 1) keeps parameter 0 at its argmax.
    levels, log_likelihood = beam_search(torch.tensor([[-1.0, 0.0], [0.0, -1.0]]), width=2)
    assert levels.tolist() == [[1, 0], [1, 1]]
    assert log_likelihood.tolist() == [0.0, -1.0]


def test_parameter_impossible_everywhere_gives_distinct_impossible_rows():
    log_p_true = torch.randint(-3, 1, (12, 3), generator=torch.Generator().manual_seed(7))
    log_p_true = log_p_true.float().index_fill(0, torch.tensor([5]), NEG_INF)
    levels, log_likelihood = beam_search(log_p_true, width=4)
    assert levels.shape == (4, 12)
    assert log_likelihood.tolist() == [NEG_INF] * 4
    assert len(set(map(tuple, levels.tolist()))) == 4


@pytest.mark.parametrize("dtype", DTYPES)
def test_paper_sized_table(dtype):
    generator = torch.Generator().manual_seed(0)
    log_p_true = torch.randn(48, 21, generator=generator, dtype=dtype).log_softmax(-1)
    levels, log_likelihood = beam_search(log_p_true, width=8)
    assert levels.shape == (8, 48) and log_likelihood.shape == (8,)
    assert bool(((levels >= 0) & (levels < 21)).all())
    assert bool((log_likelihood[:-1] >= log_likelihood[1:]).all())
    assert len(set(map(tuple, levels.tolist()))) == 8
    torch.testing.assert_close(log_p_true.gather(1, levels.T).sum(0), log_likelihood)
    assert levels[0].tolist() == log_p_true.argmax(-1).tolist()


@pytest.mark.parametrize("dtype", DTYPES)
def test_log_domain_does_not_underflow(dtype):
    # Each probability is e^-200: a product of 48 underflows to 0 even in float64 (h2sl's bug).
    log_p_true = torch.full((48, 21), -200.0, dtype=dtype).index_fill(1, torch.tensor([3]), -199.0)
    levels, log_likelihood = beam_search(log_p_true, width=8)
    assert levels[0].tolist() == [3] * 48
    assert log_likelihood[0].item() == -199.0 * 48
    assert log_likelihood[1:].tolist() == [-199.0 * 47 - 200.0] * 7


@pytest.mark.parametrize("dtype", DTYPES)
def test_paper_sized_table_with_ties_matches_sequential_reference(dtype):
    generator = torch.Generator().manual_seed(1)
    log_p_true = torch.randint(-3, 1, (48, 21), generator=generator).to(dtype)
    assert_matches(log_p_true, 8, sequential)


@pytest.mark.parametrize("dtype", DTYPES)
def test_top_beam_is_per_parameter_argmax(dtype):
    generator = torch.Generator().manual_seed(2)
    for num_params, num_levels, width in [(48, 21, 8), (5, 3, 4), (3, 6, 1), (12, 2, 32)]:
        log_p_true = torch.randint(-4, 1, (num_params, num_levels), generator=generator)
        log_p_true = log_p_true.to(dtype)
        levels, log_likelihood = beam_search(log_p_true, width)
        assert levels[0].tolist() == log_p_true.argmax(-1).tolist()
        assert log_likelihood[0].item() == log_p_true.max(-1).values.sum().item()


def _tied_batch(batch, num_params, num_levels, dtype, seed):
    generator = torch.Generator().manual_seed(seed)
    log_p_true = torch.randint(-3, 1, (batch, num_params, num_levels), generator=generator)
    log_p_true = log_p_true.to(dtype)
    impossible = torch.rand(log_p_true.shape, generator=generator) < 0.2
    return log_p_true.masked_fill(impossible, NEG_INF)


SHAPES = [(5, 48, 21, 8), (4, 7, 5, 6), (3, 3, 2, 10), (2, 1, 4, 3), (3, 6, 1, 2), (2, 9, 3, 1)]


@pytest.mark.parametrize("dtype", DTYPES)
@pytest.mark.parametrize(("batch", "num_params", "num_levels", "width"), SHAPES)
def test_batched_equals_per_item(batch, num_params, num_levels, width, dtype):
    log_p_true = _tied_batch(batch, num_params, num_levels, dtype, seed=3)
    levels, log_likelihood = beam_search(log_p_true, width)
    rows = min(width, num_levels**num_params)
    assert levels.shape == (batch, rows, num_params) and log_likelihood.shape == (batch, rows)
    for item in range(batch):
        item_levels, item_log_likelihood = beam_search(log_p_true[item], width)
        assert torch.equal(levels[item], item_levels)
        assert torch.equal(log_likelihood[item], item_log_likelihood)


@pytest.mark.parametrize("dtype", DTYPES)
@pytest.mark.parametrize("width", [2, 3, 5, 8])
def test_the_two_exact_searches_agree(width, dtype):
    # The subset search (the robot's) and the merge tree are two proofs of the same order.
    for seed, (batch, num_params, num_levels) in enumerate([(64, 48, 21), (64, 5, 3), (64, 9, 2)]):
        log_p_true = _tied_batch(batch, num_params, num_levels, dtype, seed=seed)
        log_p_true[0] = NEG_INF  # every assignment impossible: distinct rows all the same
        if num_params * (num_levels - 1) < width - 1:
            continue
        subset = search._subset_search(log_p_true, width, *search._subset_tables(width))
        tree = search._tree_search(log_p_true, width)
        finite = torch.isfinite(tree[1])
        assert torch.equal(subset[1], tree[1])
        assert torch.equal(subset[0][finite], tree[0][finite])
        assert len(set(map(tuple, subset[0][0].tolist()))) == width


def _distinct_singles_batch(batch, num_params, num_levels, dtype, seed):
    """Tables whose singles cost distinct integers 1, 2, ... (so the search takes its path
    for distinct singles) while sums of them tie (1 + 2 = 3): the listing order decides."""
    generator = torch.Generator().manual_seed(seed)
    cost = torch.stack([torch.randperm(num_params * num_levels, generator=generator)
                        for _ in range(batch)]).view(batch, num_params, num_levels)
    # each parameter's cheapest entry is its argmax (cost 0), the others cost their rank
    rank = cost.argsort(-1).argsort(-1)
    return -torch.where(rank == 0, 0, cost + 1).to(dtype)


@pytest.mark.parametrize("dtype", DTYPES)
@pytest.mark.parametrize("width", [2, 3, 5, 8])
def test_the_search_by_distinct_singles_is_the_exact_order(width, dtype):
    shapes = [(64, 48, 21), (64, 5, 3), (64, 9, 2)]
    for seed, (batch, num_params, num_levels) in enumerate(shapes):
        if num_params * (num_levels - 1) < width - 1:
            continue
        tables = [_distinct_singles_batch(batch, num_params, num_levels, dtype, seed),
                  torch.randn(batch, num_params, num_levels, dtype=dtype,
                              generator=torch.Generator().manual_seed(seed))]
        for log_p_true in tables:
            best = log_p_true.max(2, keepdim=True)
            cost = (best.values - log_p_true).scatter(2, best.indices, math.inf).flatten(1)
            first = cost.topk(width, dim=1, largest=False).values
            assert bool((first[:, 1:] > first[:, :-1]).all())  # the path under test is taken
            subset = search._subset_search(log_p_true, width, *search._subset_tables(width))
            tree = search._tree_search(log_p_true, width)
            assert torch.equal(subset[0], tree[0])
            # equal sums, by another order of additions (exact on the integer tables)
            torch.testing.assert_close(subset[1], tree[1])
            # a batch with one tied table searches every table by the general path: the same
            mixed = torch.cat([log_p_true, torch.zeros_like(log_p_true[:1])])
            together = search._subset_search(mixed, width, *search._subset_tables(width))
            assert torch.equal(together[0][:-1], subset[0])
            assert torch.equal(together[1][:-1], subset[1])


def test_empty_batch():
    levels, log_likelihood = beam_search(torch.zeros(0, 48, 21), width=8)
    assert levels.shape == (0, 8, 48) and log_likelihood.shape == (0, 8)


def _script(width: int) -> torch.jit.ScriptModule:
    with warnings.catch_warnings():
        # TorchScript is deprecated since torch 2.9 but is the robot's artifact format.
        warnings.simplefilter("ignore", DeprecationWarning)
        return torch.jit.script(BeamSearch(width))


@pytest.mark.parametrize("dtype", DTYPES)
def test_scripted_and_owned_equal_eager(dtype):
    # search_owned may overwrite its table and must give the same bits as forward
    for width in sorted({width for *_, width in SHAPES}):
        scripted, eager = _script(width), BeamSearch(width)
        for batch, num_params, num_levels, _ in SHAPES:
            for log_p_true in (_tied_batch(batch, num_params, num_levels, dtype, seed=4),
                               torch.randn(batch, num_params, num_levels, dtype=dtype,
                                           generator=torch.Generator().manual_seed(4))):
                expected = eager(log_p_true)
                for got in (scripted(log_p_true), scripted.search_owned(log_p_true.clone()),
                            eager.search_owned(log_p_true.clone())):
                    for a, b in zip(got, expected, strict=True):
                        assert torch.equal(a, b)


def test_scripted_module_survives_save_and_load(tmp_path):
    path = tmp_path / "beam_search.pt"
    _script(8).save(str(path))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        loaded = torch.jit.load(str(path))
    log_p_true = _tied_batch(2, 48, 21, torch.float32, seed=5)
    for got, expected in zip(loaded(log_p_true), beam_search(log_p_true, 8), strict=True):
        assert torch.equal(got, expected)


def test_torch_export_equals_eager():
    log_p_true = _tied_batch(2, 48, 21, torch.float32, seed=6)
    program = torch.export.export(BeamSearch(8), (log_p_true,))
    for got, expected in zip(program.module()(log_p_true), beam_search(log_p_true, 8), strict=True):
        assert torch.equal(got, expected)


@pytest.mark.parametrize(
    ("log_p_true", "width", "message"),
    [
        (torch.zeros(21), 8, "P x L or B x P x L"),
        (torch.zeros(1, 2, 48, 21), 8, "P x L or B x P x L"),
        (torch.zeros(48, 21, dtype=torch.long), 8, "floating point"),
        (torch.zeros(0, 21), 8, "at least one parameter"),
        (torch.zeros(48, 0), 8, "at least one parameter"),
        (torch.tensor([[0.0, math.nan]]), 8, "NaN"),
        (torch.tensor([[0.0, math.inf]]), 8, r"\+inf"),
        ([[0.0, 1.0]], 8, "torch.Tensor"),
        (torch.zeros(48, 21), 0, "width"),
        (torch.zeros(48, 21), -1, "width"),
        (torch.zeros(48, 21), 2.0, "width"),
        (torch.zeros(48, 21), True, "width"),
    ],
)
def test_beam_search_rejects_bad_input_in_one_line(log_p_true, width, message):
    with pytest.raises(ValueError, match=message) as error:
        beam_search(log_p_true, width)
    assert "\n" not in str(error.value)
    assert error.traceback[-1].path.name == "search.py"  # raised by the checks, not by torch


def test_beam_search_module_rejects_bad_width():
    with pytest.raises(ValueError, match="width"):
        BeamSearch(0)


@pytest.mark.parametrize("dtype", DTYPES)
def test_sample_shapes(dtype):
    log_p_true = torch.randn(48, 21, dtype=dtype)
    draws = sample(log_p_true, 5)
    assert draws.shape == (5, 48) and draws.dtype == torch.long
    assert bool(((draws >= 0) & (draws < 21)).all())
    assert sample(log_p_true.expand(3, 48, 21), 7).shape == (3, 7, 48)


def test_sample_is_reproducible_with_a_seeded_generator():
    log_p_true = torch.randn(2, 48, 21)

    def draw(seed):
        return sample(log_p_true, 50, generator=torch.Generator().manual_seed(seed))

    assert torch.equal(draw(0), draw(0))
    assert not torch.equal(draw(0), draw(1))


@pytest.mark.parametrize("dtype", DTYPES)
@pytest.mark.parametrize("temperature", [1.0, 2.5])
def test_sample_frequencies_match_softmax(dtype, temperature):
    # Unnormalized on purpose: the distribution is softmax(log_p_true / temperature).
    log_p_true = torch.tensor([[0.5, -0.3, -1.2], [2.0, 2.0, NEG_INF]], dtype=dtype)
    n = 40_000
    draws = sample(log_p_true, n, temperature, generator=torch.Generator().manual_seed(0))
    frequencies = torch.stack([torch.bincount(draws[:, p], minlength=3) for p in range(2)]) / n
    expected = torch.softmax(log_p_true.double() / temperature, dim=-1)
    # 5 standard deviations of a frequency at p = 1/2 over 40,000 draws is 0.0125.
    torch.testing.assert_close(frequencies.double(), expected, rtol=0.0, atol=0.0125)
    assert bool((draws[:, 1] != 2).all())  # -inf is never drawn


def test_sample_low_temperature_concentrates_on_argmax():
    generator = torch.Generator().manual_seed(0)
    log_p_true = torch.randn(2, 48, 21, generator=generator)
    argmax = log_p_true.argmax(-1, keepdim=True)
    # A margin of 1 at temperature 0.01 leaves the runner-up a probability of about e^-100.
    log_p_true = log_p_true.scatter_add(-1, argmax, torch.ones_like(log_p_true))
    draws = sample(log_p_true, 200, temperature=0.01, generator=generator)
    assert torch.equal(draws, argmax.transpose(1, 2).expand(2, 200, 48))


@pytest.mark.parametrize(
    ("log_p_true", "n", "temperature", "message"),
    [
        (torch.zeros(48, 21), 5, 0.0, "temperature"),
        (torch.zeros(48, 21), 5, -1.0, "temperature"),
        (torch.zeros(48, 21), 5, math.nan, "temperature"),
        (torch.zeros(48, 21), 5, math.inf, "temperature"),
        (torch.zeros(48, 21), 0, 1.0, "n must be"),
        (torch.zeros(21), 5, 1.0, "P x L or B x P x L"),
        (torch.tensor([[0.0, math.nan]]), 5, 1.0, "NaN"),
        (torch.tensor([[0.0, -1.0], [NEG_INF, NEG_INF]]), 5, 1.0, r"log_p_true\[1\] is -inf"),
    ],
)
def test_sample_rejects_bad_input_in_one_line(log_p_true, n, temperature, message):
    with pytest.raises(ValueError, match=message) as error:
        sample(log_p_true, n, temperature)
    assert "\n" not in str(error.value)


def test_docstring_examples():
    results = doctest.testmod(search)
    assert results.attempted >= 3 and results.failed == 0


def test_top_beam_of_a_trained_model_is_the_labelled_levels():
    """On its training contexts the trained factor graph's best beam is the GA's gait."""
    import yaml
    from conftest import synthetic_library

    from dcgait.factor_graph import FactorGraph
    from dcgait.features import Discretization, FeatureSpec
    from dcgait.training import LabelledSet, train

    root = __import__("pathlib").Path(__file__).resolve().parent.parent
    paper = root / "dcgait/conf/features/paper.yaml"
    spec = FeatureSpec.from_dict(yaml.safe_load(paper.read_text()))
    discretization = Discretization(spec.levels)
    library = synthetic_library(12, seed=5)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # two threads on two shared cores stall every small matmul
    try:
        model, _ = train(FactorGraph(spec), LabelledSet.from_library(
            library, spec, discretization), seed=0)
    finally:
        torch.set_num_threads(threads)
    for example in library:
        levels, params, loglik = model.beams(example.morphology, example.obstacle_height,
                                             example.behavior)
        assert levels.shape == (8, 48) and params.shape == (8, 48)
        assert torch.equal(levels[0], discretization.to_levels(example.params_tensor()))
        assert torch.equal(params, discretization.to_values(levels).double())
        assert (loglik[:-1] >= loglik[1:]).all()
    # beams, then draws that a seeded generator repeats, each with its levels' log-likelihood
    example = library[0]
    args = (example.morphology, example.obstacle_height, example.behavior, 8, 12)
    levels, params, loglik = model.candidates(*args, torch.Generator().manual_seed(1))
    again = model.candidates(*args, torch.Generator().manual_seed(1))
    assert levels.shape == (12, 48) and torch.equal(levels, again[0])
    beams = model.beams(*args[:4])
    assert torch.equal(levels[:8], beams[0]) and torch.equal(loglik[:8], beams[2])
    table = model.log_p_true(spec.context_features(example.morphology, example.obstacle_height,
                                                   example.behavior)[None].float())[0].double()
    assert torch.equal(table, model.context_table(example.morphology, example.obstacle_height,
                                                  example.behavior))
    assert torch.allclose(loglik[8:], table.gather(1, levels[8:].T).sum(0))
    assert torch.equal(params, discretization.to_values(levels).double())
    # whole library gaits ranked for the context: its own gait first, each a library gait
    gaits = torch.stack([ex.params_tensor() for ex in library])
    ranked, scores = model.rank(gaits, example.morphology, example.obstacle_height,
                                example.behavior, n=5)
    assert all(torch.equal(a, b) for a, b in zip(
        (ranked, scores), search.rank_gaits(table, discretization, gaits, n=5)))
    snapped = discretization.to_values(discretization.to_levels(gaits)).double()
    assert ranked.shape == (5, 48) and (scores[:-1] >= scores[1:]).all()
    assert torch.equal(ranked[0], snapped[0])
    assert all(any(torch.equal(r, s) for s in snapped) for r in ranked)
    assert torch.allclose(scores, table.gather(
        1, discretization.to_levels(ranked).T).sum(0))
    # as given: the same ranking, each candidate a library gait itself, duplicates once
    raw, raw_scores = model.rank(torch.cat([gaits, gaits]), example.morphology,
                                 example.obstacle_height, example.behavior, n=5, snap=False)
    assert torch.equal(raw[0], gaits[0].double()) and raw_scores[0] == scores[0]
    assert all(any(torch.equal(r, g) for g in gaits.double()) for r in raw)
    assert len({tuple(r.tolist()) for r in raw}) == 5 and (raw_scores[:-1] >= raw_scores[1:]).all()
    assert torch.equal(raw_scores, table.gather(1, discretization.to_levels(raw).T).sum(0))
    # refined: each ranked gait, a parameter moved only to a better-scoring neighbouring level
    from conftest import ROBOTS
    total = 0
    for robot, height in [(r, h) for r in ROBOTS[:6] for h in (0.0, 0.015, 0.047)]:
        raw, raw_scores = model.rank(gaits, robot, height, n=5, snap=False)
        table = model.log_p_true(spec.context_features(robot, height, "walk")[None].float())
        table = table[0].double()
        refined, refined_scores = model.refine(gaits, robot, height, n=5)
        raw_levels, new_levels = (discretization.to_levels(p) for p in (raw, refined))
        moved = refined != raw
        total += int(moved.sum())
        assert torch.equal(moved, new_levels != raw_levels)  # values kept where not moved
        assert bool(((new_levels - raw_levels).abs() <= 1).all())
        own, now = (table.gather(1, lv.T).T for lv in (raw_levels, new_levels))
        assert bool((now[moved] > own[moved]).all())
        assert torch.allclose(refined_scores, now.sum(-1))
        assert bool((refined_scores >= raw_scores).all())
        assert torch.equal(model.refine(gaits, robot, height, n=5, reach=0)[0], raw)
        assert torch.equal(search.refine_gaits(table, discretization, gaits, n=5)[0], refined)
    assert total > 0
