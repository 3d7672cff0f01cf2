"""Search the factor graph's inferred distribution: exact beam search and informed sampling.

The factor graph scores every parameter ``p`` at every level ``l`` with
``log_p_true[p, l] = log p(phi_p = true | l, p, B, E, M)``. The correspondences are independent
given the context (the paper's eq. 7), so the log-likelihood of a joint assignment
``x = (x_1, ..., x_P)`` is a sum of independent terms::

    log_likelihood(x) = sum_p log_p_true[p, x_p]

computed as a sum, never as a product of raw probabilities (48 small probabilities underflow, as
h2sl's beam search does).

**Order.** Each parameter ranks its levels by ``log_p_true``, the lower level first among equal
values; ``rank_p(l) = 0`` is the argmax. Assignments are ordered by higher log-likelihood, then
by the lexicographically smaller rank vector ``(rank_1(x_1), ..., rank_P(x_P))``: among equal
log-likelihoods, earlier parameters keep their better-ranked levels, and the top assignment is
the per-parameter argmax. :func:`beam_search` returns exactly the first ``min(width, L ** P)``
assignments of this order among those of finite log-likelihood. Rows of log-likelihood ``-inf``
(returned only when fewer than ``width`` are finite) are distinct assignments in a deterministic
order, not necessarily this one: a sum with ``-inf`` loses the strict inequalities the pruning below
needs. "Exactly" is up to the rounding of the sums: exact for exactly representable sums (e.g.
integer-valued tables); otherwise sums equal within rounding may be ordered either way.

**Why the pruning is exact** (``k = width``, finite log-likelihoods). Replacing part of an
assignment by a part that comes earlier in the same order gives an earlier assignment, since
sums keep strict inequalities and equal sums fall to the rank vector. Hence:

1. *Levels.* A level of rank ``>= k`` in its own parameter is not in the joint top-k: the ``k``
   better levels of that parameter each give an earlier assignment.
2. *Parameters.* Let ``single(p)`` be the argmax with parameter ``p`` at its rank-1 level; it
   costs ``best_p - second_p``. An assignment that moves ``p`` off its argmax is not earlier
   than ``single(p)``, and the singles are ordered by cost (equal costs: the later parameter
   first, by the rank vector). If ``single(p)`` is not among the ``k`` cheapest, those ``k``
   singles and the argmax all precede every assignment that moves ``p``. So only the ``k``
   parameters with the cheapest single deviations are searched; the others stay at their argmax.
3. *Merging.* Split the parameters into blocks ``a`` and ``b``; ``x = (a, b)`` scores
   ``s(a) + s(b)``. By the argument of 1, ``x`` in the joint top-k needs ``a`` in the top-k of
   block ``a`` and ``b`` in the top-k of block ``b``, so the top-k of the ``k x k`` grid of sums
   of the two blocks' beams is the top-k of both blocks together.

**Subsets of single deviations** (``2 <= k <= 8`` and ``P (L - 1) >= k - 1``, the robot's
case). Let a *single* be the argmax with one parameter moved to one other level; singles are
ordered like assignments (cost ``best_p - log_p_true[p, l]``, then the later parameter, then
the better rank). An assignment that moves a parameter to a level whose single is not among
the ``k - 1`` first singles is preceded by that single (it costs at least as much and its
rank vector is lexicographically larger), hence by those ``k - 1`` singles and the argmax: it
is not in the top-k. So the top-k assignments are the argmax moved by *subsets* of the first
``k - 1`` singles, at most one per parameter. List those singles by parameter, and within a
parameter by rank; then the rank vector of a subset compares as its bit mask (bit ``j`` set:
single ``j`` applied), because a parameter's block of bits outweighs every later parameter's
and a worse rank is a higher bit. A subset is preceded by each of its proper subsets, so only
subsets of at most ``log2(k)`` singles can be in the top-k (64 for width 8), and a stable
ascending sort of their costs in the order of their masks, invalid subsets (two singles of
one parameter) last, is therefore the exact order. The first singles come from the
``k - 1`` parameters of the cheapest rank-1 singles (2. above), so only their rows are
searched; no parameter's levels are ranked in full. When the ``k`` cheapest entries of the
whole table's costs (argmax entries ``+inf``) are distinct, the first ``k - 1`` singles are
finite with no tie for the order to break, so one ``topk`` of all ``P x L`` costs gives them
in order and nothing is sorted but the ``k - 1`` singles and the subsets. The shipped model's
tables take this route (in 2,000 random contexts); tables with ties there take the one above
(both are tested against the merge tree), which ``torch.export``, not branching on data,
always traces.

Otherwise the searched parameters are merged pairwise in a balanced binary tree:
``ceil(log2(min(k, P)))`` batched steps that each merge all pairs at once (3. above). The
leaves are padded to a power of two with neutral factors (one option of log-likelihood 0, the
others ``-inf``) placed *first*, where their ``-inf`` options are lexicographically last, so
they never displace a real assignment. Between merges every beam is kept in
rank-lexicographic order, so the flat index ``i * k + j`` of a grid cell is the order of the
joined rank vectors and a stable descending sort of the grid breaks equal sums exactly.

**Sampling** draws each parameter independently from ``softmax(log_p_true[p] / temperature)``,
the informed sampling distribution (against the paper's uninformed uniform baseline).
"""

from __future__ import annotations

import functools
import math
import numbers

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from ._checks import is_int

__all__ = ["BeamSearch", "beam_search", "rank_gaits", "refine_gaits", "sample",
           "table_candidates"]


#: The widest beam searched by subsets of single deviations (its tables grow as ``2 ** width``
#: squared).
_SUBSET_WIDTH = 8


@functools.cache
def _subset_tables(width: int) -> tuple[Tensor, Tensor, Tensor, Tensor]:
    """Constant tables of the subset search of ``width`` (``k = width - 1`` singles).

    Returns:
        ``members`` (long ``S x k``, the subsets of at most ``log2(width)`` singles in
        ascending order of their bit masks; a row's entry ``j`` is 1 where the subset applies
        single ``j``), ``member_mask`` (the same, bool), ``penalty`` (float64
        ``2**(k-1) x S``: NaN where a subset applies two singles of
        one parameter, given the *pattern* of which neighbours in the list of singles share a
        parameter, bit ``j``: singles ``j`` and ``j + 1`` do; else 0) and ``powers`` (long
        ``k - 1``, ``2 ** j``). Empty tensors for widths the subset search does not take.
    """
    if not 2 <= width <= _SUBSET_WIDTH:
        empty = torch.zeros(0, 0, dtype=torch.long)
        return empty, empty.bool(), empty.double(), torch.zeros(0, dtype=torch.long)
    k = width - 1
    # A subset's proper subsets all precede it, so one of more than log2(width) singles never
    # makes the top `width`; the others stay in ascending order of their masks.
    masks = [s for s in range(2**k) if 2 ** bin(s).count("1") <= width]
    members = (torch.tensor(masks).unsqueeze(1) >> torch.arange(k)) & 1
    neighbours = (torch.arange(2 ** (k - 1)).unsqueeze(1) >> torch.arange(k - 1)) & 1
    invalid = torch.zeros(2 ** (k - 1), len(masks), dtype=torch.bool)
    for j in range(k):
        for m in range(j + 1, k):
            # singles are listed by parameter, so j and m share one iff every neighbour between does
            shared = neighbours[:, j:m].all(1)
            invalid |= shared.unsqueeze(1) & (members[:, j] & members[:, m]).bool().unsqueeze(0)
    penalty = torch.zeros(invalid.shape, dtype=torch.float64).masked_fill(invalid, math.nan)
    return members, members.bool(), penalty, 2 ** torch.arange(k - 1)


def _beam_search(log_p_true: Tensor, width: int, members: Tensor, member_mask: Tensor,
                 penalty: Tensor, powers: Tensor, overwrite: bool = False
                 ) -> tuple[Tensor, Tensor]:
    """Exact top-``width`` joint assignments; the TorchScript-able core, without input checks.

    Args:
        log_p_true: ``B x P x L`` floating log-likelihoods without NaN or ``+inf``.
        width: The beam width, ``>= 1``.
        members, member_mask, penalty, powers: :func:`_subset_tables` of ``width``.
        overwrite: whether the search may overwrite ``log_p_true`` (a table its caller no
            longer needs), saving a temporary of its size.

    Returns:
        ``levels`` (long, ``B x R x P``) and ``log_likelihood`` (``B x R``), best first, with
        ``R = min(width, L ** P)``.
    """
    batch, num_params, num_levels = log_p_true.shape
    if members.numel() > 0 and num_params * (num_levels - 1) >= width - 1:
        return _subset_search(log_p_true, width, members, member_mask, penalty, powers,
                              overwrite)
    return _tree_search(log_p_true, width)


def _subset_search(log_p_true: Tensor, width: int, members: Tensor, member_mask: Tensor,
                   penalty: Tensor, powers: Tensor, overwrite: bool = False
                   ) -> tuple[Tensor, Tensor]:
    """The top-``width`` by subsets of the first ``width - 1`` singles (module docstring).

    Needs the tables of :func:`_subset_tables` and ``P * (L - 1) >= width - 1``; with
    ``overwrite``, ``log_p_true`` becomes the costs.
    """
    batch, num_params, num_levels = log_p_true.shape
    k = width - 1
    dtype = log_p_true.dtype
    # The lowest level among equal maxima, as the order wants.
    best, argmax = log_p_true.max(2, keepdim=True)  # B x P x 1
    # Every single's cost, flat index p * L + level; the argmax itself +inf.
    cost = torch.sub(best, log_p_true, out=log_p_true) if overwrite else best - log_p_true
    cost = cost.scatter_(2, argmax, math.inf).flatten(1)
    value, first = torch.topk(cost, k + 1, dim=1, largest=False)
    if _may_branch() and bool((value.narrow(1, 0, k) < value.narrow(1, 1, k)).all()):
        # The k + 1 smallest costs are distinct (so finite, and no argmax): the first k
        # singles are topk's, in its order, with no tie for the order to break.
        param, by_param = torch.sort(torch.div(first.narrow(1, 0, k), num_levels,
                                               rounding_mode="floor"),
                                     dim=1, descending=True, stable=True)
        level = torch.remainder(first.gather(1, by_param), num_levels)
        single_cost = value.gather(1, by_param)
    else:
        param, level, single_cost = _first_singles(cost.view_as(log_p_true), argmax, k)
    # Listed by parameter (the later first) and, within one, by rank: the order that makes a
    # subset's bit mask its rank vector's order.
    pattern = torch.matmul((param.narrow(1, 1, k - 1) == param.narrow(1, 0, k - 1))
                           .to(torch.long), powers)
    # A sum by selection, not a product (0 * inf would be NaN); a subset's other entries
    # are its penalty, 0 or NaN (an invalid subset leaves out at least one of the k singles).
    subset_cost = torch.where(member_mask, single_cost.unsqueeze(1), penalty.to(dtype)
                              .index_select(0, pattern).unsqueeze(2)).sum(2)  # B x S
    subset_cost, subset = torch.sort(subset_cost, dim=1, stable=True)
    log_likelihood = best.sum(1) - subset_cost.narrow(1, 0, width)
    argmax = argmax.view(batch, num_params)
    shift = level - argmax.gather(1, param)
    moves = F.embedding(subset.narrow(1, 0, width), members) * shift.unsqueeze(1)
    levels = argmax.unsqueeze(1).expand(-1, width, -1).scatter_add(
        2, param.unsqueeze(1).expand(-1, width, -1), moves)
    return levels, log_likelihood


def _may_branch() -> bool:
    """Whether the search may take a path by its data (not while ``torch.export`` traces it)."""
    if torch.jit.is_scripting():
        return True
    return not torch.compiler.is_exporting()


def _first_singles(cost: Tensor, argmax: Tensor, k: int) -> tuple[Tensor, Tensor, Tensor]:
    """The first ``k`` singles in their order, ties included: each one's parameter, level and
    cost (``B x k`` each), listed by parameter (the later first) and, within one, by rank.

    ``cost`` is ``B x P x L``, ``best - log_p_true`` with each argmax ``+inf``.
    """
    batch, num_params, num_levels = cost.shape
    # Cost of each parameter's rank-1 single, parameters reversed so that a stable sort puts
    # the later parameter first among equal costs; a parameter -inf everywhere costs NaN (last).
    rank1 = cost.amin(2).flip(1)
    searched = torch.sort(torch.sort(rank1, dim=1, stable=True).indices.narrow(
        1, 0, min(k, num_params)), dim=1).values  # reversed parameter indices, ascending
    param = (num_params - 1) - searched  # B x n, descending
    # Costs of the searched parameters' singles, flat index row * L + level. The argmax itself
    # is NaN, which sorts after every level (+inf ones too); -inf - -inf is a +inf level.
    at = param.unsqueeze(2)
    rows = torch.nan_to_num(cost.gather(1, at.expand(-1, -1, num_levels)), nan=math.inf,
                            posinf=math.inf)  # nan_to_num's default would clip +inf
    rows = rows.scatter(2, argmax.gather(1, at), math.nan).flatten(1)
    first = torch.sort(rows, dim=1, stable=True).indices.narrow(1, 0, k)  # the singles' order
    row, by_row = torch.sort(torch.div(first, num_levels, rounding_mode="floor"), dim=1,
                             stable=True)
    singles = first.gather(1, by_row)
    return (param.gather(1, row), torch.remainder(singles, num_levels),
            rows.gather(1, singles))


def _tree_search(log_p_true: Tensor, width: int) -> tuple[Tensor, Tensor]:
    """The top-``width`` by parameter pruning and a merge tree (module docstring)."""
    batch, num_params, num_levels = log_p_true.shape
    num_rows = 1  # min(width, L ** P) without overflow, in few steps
    for _ in range(num_params):
        num_rows *= num_levels
        if num_rows >= width:
            break
    num_rows = min(width, num_rows)
    if num_levels == 1:
        levels = torch.zeros((batch, 1, num_params), dtype=torch.long, device=log_p_true.device)
        return levels, log_p_true.sum(dim=1)

    # Rank each parameter's levels; stable, so equal log-likelihoods rank the lower level first.
    ranked = torch.sort(log_p_true, dim=-1, descending=True, stable=True)
    beam = min(width, num_levels)
    # narrow/select rather than slicing: each `:` costs a dispatch in the hot path.
    values = ranked.values.narrow(2, 0, beam)
    levels = ranked.indices.narrow(2, 0, beam)
    if num_params <= width:
        position, log_likelihood = _merge_tree(values, width, num_rows)
        return levels.transpose(1, 2).gather(1, position.transpose(1, 2)), log_likelihood

    # Parameter pruning: only the `width` parameters whose best deviation from their argmax is
    # cheapest can deviate in the top `width`. A parameter that is -inf everywhere costs NaN;
    # wherever the sort puts it, the choice is exact, since then every assignment is -inf.
    best = ranked.values.select(2, 0)
    cost = best - ranked.values.select(2, 1)
    # Equal costs: the later parameter first, the rank-lexicographic order of single deviations.
    cheapest = torch.sort(cost.flip(-1), dim=-1, stable=True).indices.narrow(1, 0, width)
    active = torch.sort(num_params - 1 - cheapest, dim=-1).values  # B x width, ascending
    active_rows = active.unsqueeze(-1).expand(-1, -1, beam)
    position, log_likelihood = _merge_tree(values.gather(1, active_rows), width, num_rows)
    log_likelihood = log_likelihood + best.scatter(1, active, 0.0).sum(-1, keepdim=True)
    active_levels = levels.gather(1, active_rows).transpose(1, 2)
    active_levels = active_levels.gather(1, position.transpose(1, 2))  # B x R x width
    argmax = levels.select(2, 0).unsqueeze(1).expand(-1, num_rows, -1)
    active = active.unsqueeze(1).expand(-1, num_rows, -1)
    return argmax.scatter(2, active, active_levels), log_likelihood


def _merge_tree(scores: Tensor, width: int, num_rows: int) -> tuple[Tensor, Tensor]:
    """Merge factor beams pairwise in a balanced binary tree.

    Args:
        scores: ``B x F x beam`` log-likelihoods of each factor's kept levels, in rank order.
        width: The beam width.
        num_rows: Rows to return, at most the number of joint assignments of the ``F`` factors.

    Returns:
        ``position`` (long, ``B x F x R``: the rank of each factor's level in each row) and
        ``log_likelihood`` (``B x R``), best first.
    """
    batch, num_leaves, beam = scores.shape
    num_factors = 1
    while num_factors < num_leaves:
        num_factors *= 2
    num_pad = num_factors - num_leaves
    if num_pad > 0:
        # Neutral factors go first, so that their -inf options sort after every real assignment.
        pad = torch.full(
            (batch, num_pad, beam), -math.inf, dtype=scores.dtype, device=scores.device
        )
        pad.select(2, 0).fill_(0.0)
        scores = torch.cat((pad, scores), dim=1)

    pointers: list[Tensor] = []
    beams: list[int] = []
    while num_factors > 1:
        num_factors = num_factors // 2
        pairs = scores.view(batch, num_factors, 2, beam)
        grid = pairs.select(2, 0).unsqueeze(-1) + pairs.select(2, 1).unsqueeze(-2)
        grid = grid.view(batch, num_factors, beam * beam)
        # Beams are in lexicographic order, so the flat index is the lexicographic order of the
        # pair and the stable sort breaks equal sums by it.
        keep = torch.sort(grid, dim=-1, descending=True, stable=True).indices
        keep = keep.narrow(2, 0, min(width, beam * beam))
        if num_factors > 1:
            keep = torch.sort(keep, dim=-1).values  # back to lexicographic order
        scores = grid.gather(-1, keep)
        pointers.append(keep)
        beams.append(beam)
        beam = keep.size(-1)

    # Walk back down: the flat grid index of a row splits into its ranks in the two halves.
    position = torch.arange(num_rows, device=scores.device).expand(batch, 1, num_rows)
    for step in range(len(pointers) - 1, -1, -1):
        flat = pointers[step].gather(-1, position)
        left = torch.div(flat, beams[step], rounding_mode="floor")
        position = torch.stack((left, torch.remainder(flat, beams[step])), dim=2)
        position = position.view(batch, 2 * flat.size(1), num_rows)
    return position.narrow(1, num_pad, num_leaves), scores.select(1, 0).narrow(1, 0, num_rows)


class BeamSearch(nn.Module):
    """Exact beam search over the factor graph's table, as a TorchScript-able module.

    This is the module exported to the robot (``torch.jit.script(BeamSearch(8))``). It does not
    validate its input; :func:`beam_search` does.

    Args:
        width: The beam width (the paper uses 8).

    Example:
        >>> search = BeamSearch(8)  # torch.jit.script(search) for the robot
        >>> levels, log_likelihood = search(torch.randn(2, 48, 21).log_softmax(-1))
        >>> levels.shape, log_likelihood.shape
        (torch.Size([2, 8, 48]), torch.Size([2, 8]))
    """

    def __init__(self, width: int = 8) -> None:
        super().__init__()
        _check_width(width)
        self.beam_width = width
        for name, table in zip(("members", "member_mask", "penalty", "powers"),
                               _subset_tables(width)):
            self.register_buffer(name, table.clone())

    def forward(self, log_p_true: Tensor) -> tuple[Tensor, Tensor]:
        """Search a batch of tables.

        Args:
            log_p_true: ``B x P x L`` log p(phi = true | level, parameter, context), without NaN
                or ``+inf``.

        Returns:
            ``levels`` (long, ``B x R x P``) and ``log_likelihood`` (``B x R``), best first, with
            ``R = min(width, L ** P)``.
        """
        return _beam_search(log_p_true, self.beam_width, self.members, self.member_mask,
                            self.penalty, self.powers)

    @torch.jit.export
    def search_owned(self, log_p_true: Tensor) -> tuple[Tensor, Tensor]:
        """:meth:`forward` of a table the caller hands over: its contents are overwritten
        (for a batch, one batch-sized temporary fewer to allocate and fault in)."""
        return _beam_search(log_p_true, self.beam_width, self.members, self.member_mask,
                            self.penalty, self.powers, True)

    def extra_repr(self) -> str:
        return f"width={self.beam_width}"


def beam_search(log_p_true: Tensor, width: int = 8) -> tuple[Tensor, Tensor]:
    """The ``width`` most likely joint assignments of levels, exactly, best first.

    Equal log-likelihoods are ordered by the lexicographically smaller vector of per-parameter
    level ranks (module docstring), so the result is deterministic and the top row is the
    per-parameter ``argmax`` (the lowest level among equal maxima) whenever its log-likelihood
    is finite. Rows of log-likelihood ``-inf`` come last, distinct, in a deterministic order.

    Args:
        log_p_true: ``P x L`` or ``B x P x L`` floating log p(phi = true | level, parameter,
            context), e.g. ``48 x 21``. ``-inf`` marks an impossible level; NaN and ``+inf``
            are rejected.
        width: The beam width, ``>= 1``.

    Returns:
        ``levels`` (long, ``R x P`` or ``B x R x P``) and ``log_likelihood`` (``R`` or
        ``B x R``) with ``R = min(width, L ** P)``; ``log_likelihood[r]`` is
        ``sum_p log_p_true[p, levels[r, p]]`` (up to rounding, module docstring).

    Raises:
        ValueError: On a table of the wrong rank, dtype or content, or ``width < 1``.

    Example:
        >>> log_p_true = torch.tensor([[0.0, -1.0], [-2.0, -0.5]])
        >>> levels, log_likelihood = beam_search(log_p_true, width=3)
        >>> levels.tolist(), log_likelihood.tolist()
        ([[0, 1], [1, 1], [0, 0]], [-0.5, -1.5, -2.0])
    """
    _check_width(width)
    batched = _check_table(log_p_true)
    table = log_p_true if batched else log_p_true.unsqueeze(0)
    levels, log_likelihood = _beam_search(table, width, *_subset_tables(width))
    if batched:
        return levels, log_likelihood
    return levels.squeeze(0), log_likelihood.squeeze(0)


def sample(
    log_p_true: Tensor,
    n: int,
    temperature: float = 1.0,
    generator: torch.Generator | None = None,
) -> Tensor:
    """Draw levels independently per parameter from the informed sampling distribution.

    Parameter ``p`` takes level ``l`` with probability
    ``softmax(log_p_true[p] / temperature)[l]``; ``temperature -> 0`` approaches the argmax,
    large temperatures approach the uniform distribution.

    Args:
        log_p_true: ``P x L`` or ``B x P x L`` floating table, as for :func:`beam_search`;
            every parameter needs at least one level that is not ``-inf``.
        n: Number of draws, ``>= 1``.
        temperature: Softmax temperature, finite and ``> 0``.
        generator: Source of randomness; the same seed gives the same draws.

    Returns:
        Long levels, ``n x P`` or ``B x n x P``.

    Raises:
        ValueError: On a bad table, ``n`` or ``temperature``.

    Example:
        >>> generator = torch.Generator().manual_seed(0)
        >>> sample(torch.zeros(48, 21), 5, generator=generator).shape
        torch.Size([5, 48])
    """
    if not is_int(n) or n < 1:
        raise ValueError(f"n must be a positive int, got {n!r}")
    if (
        isinstance(temperature, bool)
        or not isinstance(temperature, numbers.Real)
        or not math.isfinite(temperature)
        or temperature <= 0
    ):
        raise ValueError(f"temperature must be a finite number > 0, got {temperature!r}")
    batched = _check_table(log_p_true)
    impossible = torch.isneginf(log_p_true).all(dim=-1)
    if bool(impossible.any()):
        index = ", ".join(str(int(i)) for i in impossible.nonzero()[0])
        raise ValueError(f"log_p_true[{index}] is -inf at every level; nothing to sample")
    table = log_p_true if batched else log_p_true.unsqueeze(0)
    probs = torch.softmax(table / temperature, dim=-1)
    draws = torch.multinomial(probs.flatten(0, 1), n, replacement=True, generator=generator)
    draws = draws.view(table.shape[0], table.shape[1], n).transpose(1, 2).contiguous()
    return draws if batched else draws.squeeze(0)


def _check_width(width: int) -> None:
    if not is_int(width) or width < 1:
        raise ValueError(f"width must be a positive int, got {width!r}")


def _check_table(log_p_true: Tensor) -> bool:
    """Validate a ``P x L`` or ``B x P x L`` table; return whether it is batched."""
    if not isinstance(log_p_true, Tensor):
        raise ValueError(f"log_p_true must be a torch.Tensor, got {type(log_p_true).__name__}")
    if log_p_true.ndim not in (2, 3):
        raise ValueError(
            f"log_p_true must be P x L or B x P x L, got shape {tuple(log_p_true.shape)}"
        )
    if not log_p_true.is_floating_point():
        raise ValueError(f"log_p_true must be floating point, got {log_p_true.dtype}")
    if log_p_true.shape[-2] == 0 or log_p_true.shape[-1] == 0:
        raise ValueError(
            f"log_p_true needs at least one parameter and one level, got shape "
            f"{tuple(log_p_true.shape)}"
        )
    if log_p_true.numel() == 0:
        return log_p_true.ndim == 3
    # One reduction finds both: max propagates NaN, and +inf is the only larger value.
    peak = float(log_p_true.max())
    if math.isnan(peak):
        raise ValueError("log_p_true contains NaN")
    if peak == math.inf:
        # +inf - inf is NaN: a single +inf would make the sums undefined.
        raise ValueError("log_p_true contains +inf; log-likelihoods must be < +inf")
    return log_p_true.ndim == 3


# -- one context's table: candidates, and whole gaits ranked and refined ---------------------------


def table_candidates(table: Tensor, width: int, candidates: int,
                     generator: torch.Generator | None = None) -> tuple[Tensor, Tensor]:
    """A ``P x L`` table's ``width`` beams, then ``candidates - width`` draws from its
    per-parameter distributions: ``levels`` (``max(candidates, R) x P``) and their
    log-likelihoods, beams first."""
    levels, log_likelihood = beam_search(table, width)
    if candidates > len(levels):
        draws = sample(table, candidates - len(levels), generator=generator)
        levels = torch.cat([levels, draws])
        log_likelihood = torch.cat([log_likelihood, table.gather(1, draws.T).sum(0)])
    return levels, log_likelihood


def rank_gaits(table: Tensor, discretization, gaits: Tensor, n: int = 8, snap: bool = True,
               ) -> tuple[Tensor, Tensor]:
    """Whole gaits ranked by one context's table: a latent gait mode whose values are
    ``gaits`` (e.g. a library's), each scored by the sum over parameters of the table's log p
    of its level. Unlike the beams, every candidate is one coherent gait rather than
    per-parameter levels combined from different ones.

    Args:
        table: ``P x L`` float64 ``log_p_true`` of the context
            (:meth:`dcgait.factor_graph.FactorGraph.context_table`).
        discretization: the table's :class:`~dcgait.features.Discretization`.
        gaits: ``G x 48`` parameter vectors, scored by their levels on the grid.
        snap: return the ranked gaits on the grid (the model's own vocabulary: distinct level
            vectors) rather than as given (distinct gaits, equal scores in the given order).

    Returns:
        ``(params, log_likelihood)``: the ``min(n, G')`` best of the ``G'`` distinct gaits
        (``float64``, best first) and their scores.
    """
    if snap:
        levels = torch.unique(discretization.to_levels(gaits), dim=0)
        candidates = discretization.to_values(levels).double()
    else:
        candidates = gaits.double()[_first_distinct(gaits)]
        levels = discretization.to_levels(candidates)
    scores = table.gather(1, levels.T).sum(0)
    order = torch.argsort(scores, descending=True, stable=True)[:n]
    return candidates[order], scores[order]


def refine_gaits(table: Tensor, discretization, gaits: Tensor, n: int = 8, reach: int = 1,
                 ) -> tuple[Tensor, Tensor]:
    """Whole gaits ranked by one context's table, each then adapted to the context.

    The ``n`` best of :func:`rank_gaits` (as given, ``snap=False``); in each, every parameter
    moves to the level the table scores highest among the levels within ``reach`` of its
    own, where that level scores strictly higher; a parameter that does not move keeps its
    value as given. The gait stays the coherent library gait except where the model's
    context-dependent factors prefer a neighbouring level (the ``near`` value tests see one
    level either side), which is what the factors can add to retrieval: a library gait moved
    towards the context rather than a combination of levels from several gaits.

    Returns:
        ``(params, log_likelihood)``: ``min(n, G')`` gaits (``float64``), in the ranking's
        order, and their scores after the moves.
    """
    if not is_int(reach) or reach < 0:
        raise ValueError(f"reach must be an int >= 0, got {reach!r}")
    ranked, _ = rank_gaits(table, discretization, gaits, n, snap=False)
    levels = discretization.to_levels(ranked)  # n x 48
    window = (levels.unsqueeze(-1) + torch.arange(-reach, reach + 1)).clamp(
        0, table.shape[1] - 1)  # n x 48 x (2 reach + 1)
    scores = table.unsqueeze(0).expand(len(levels), -1, -1).gather(2, window)
    best, at = scores.max(-1)
    own = table.gather(1, levels.T).T
    moved = best > own
    refined = torch.where(moved, window.gather(2, at.unsqueeze(-1)).squeeze(-1), levels)
    params = torch.where(moved, discretization.to_values(refined).double(), ranked)
    return params, torch.where(moved, best, own).sum(-1)


def _first_distinct(rows: Tensor) -> list[int]:
    """Indices of the first occurrence of each distinct row, in order."""
    first: dict[tuple, int] = {}
    for i, row in enumerate(rows.tolist()):
        first.setdefault(tuple(row), i)
    return list(first.values())
