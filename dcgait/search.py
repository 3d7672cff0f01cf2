"""Search the factor graph's inferred distribution: exact beam search and informed sampling.

The factor graph scores every parameter ``p`` at every level ``l`` with
``log_p_true[p, l] = log p(phi_p = true | l, p, B, E, M)``. Because the correspondence
variables are independent given the context (the paper's eq. 7), the log-likelihood of a joint
assignment ``x = (x_1, ..., x_P)`` is a sum of independent terms::

    log_likelihood(x) = sum_p log_p_true[p, x_p]

and it is computed as such, never as a product of raw probabilities (48 factors of small
probabilities underflow, as h2sl's beam search does).

Assignments are ranked by a total order: higher log-likelihood first, and among equal
log-likelihoods the lexicographically smaller level vector first (lower level of the first
parameter first, then the second, ...). Under this order the beam search is the exact top-k,
for two reasons.

* **Pruning a factor to its own top-k is exact.** If ``x_p`` is not among the ``k`` best levels
  of parameter ``p``, the ``k`` levels that beat it each give an assignment that beats ``x``
  (same other levels, higher or equal score, lexicographically smaller on a tie), so ``x`` is
  not in the joint top-k.
* **Merging two beams is exact.** Split the parameters into a left block ``a`` and a right block
  ``b``; ``x = (a, b)`` scores ``s(a) + s(b)``. By the same argument, ``x`` in the joint top-k
  needs ``a`` in the left block's top-k and ``b`` in the right block's top-k, so the top-k of the
  ``k x k`` grid of sums of the two beams is the top-k of the union of both blocks.

The parameters are therefore merged pairwise in a balanced binary tree: ``ceil(log2 P)`` steps
(6 for the paper's 48 parameters) that each merge all pairs at once, instead of ``P`` sequential
steps. The number of factors is padded to a power of two with neutral factors (one option of
log-likelihood 0, the others ``-inf``) placed *before* the real parameters, so that any
assignment using a padded ``-inf`` option is lexicographically larger than every real assignment
and never displaces one, not even a real assignment of log-likelihood ``-inf``.

Ties are exact because every beam is kept in lexicographic order between merges: the flattened
grid index ``i * k + j`` of a pair of beam entries is then the lexicographic order of their
concatenation, and a stable descending sort of the grid breaks score ties by it.

A space with fewer than ``width`` assignments (``L ** P < width``) returns all of them, so the
number of rows returned is ``min(width, L ** P)``. Log-likelihoods may be ``-inf`` (impossible
levels); such assignments are ranked last, by the same lexicographic rule.

Sampling draws each parameter independently from ``softmax(log_p_true[p] / temperature)``, the
informed sampling distribution that replaces the uninformed uniform baseline.
"""

from __future__ import annotations

import math

import torch
from torch import Tensor, nn

__all__ = ["BeamSearch", "beam_search", "sample"]


def _beam_search(log_p_true: Tensor, width: int) -> tuple[Tensor, Tensor]:
    """Exact top-``width`` joint assignments; TorchScript-able core without input checks.

    Args:
        log_p_true: ``B x P x L`` floating log-likelihoods without NaN or ``+inf``.
        width: The beam width, ``>= 1``.

    Returns:
        ``levels`` (long, ``B x R x P``) and ``log_likelihood`` (``B x R``), best first, with
        ``R = min(width, L ** P)``.
    """
    batch, num_params, num_levels = log_p_true.shape
    num_rows = 1
    for _ in range(num_params):
        num_rows = min(width, num_rows * num_levels)
    # Stable descending sort: equal scores keep the lower level first.
    leaf = torch.sort(log_p_true, dim=-1, descending=True, stable=True).indices
    leaf = leaf[:, :, : min(width, num_levels)]
    if num_params == 1:
        return leaf.transpose(1, 2), log_p_true.gather(-1, leaf).squeeze(1)

    num_factors = 1
    while num_factors < num_params:
        num_factors *= 2
    num_pad = num_factors - num_params
    # Between merges every beam is in lexicographic order; for one factor that is level order.
    levels = torch.sort(leaf, dim=-1).values
    scores = log_p_true.gather(-1, levels)
    if num_pad > 0:
        pad_scores = torch.full(
            (batch, num_pad, levels.size(-1)),
            -math.inf,
            dtype=scores.dtype,
            device=scores.device,
        )
        pad_scores[:, :, 0] = 0.0
        scores = torch.cat((pad_scores, scores), dim=1)
        levels = torch.cat((torch.zeros_like(pad_scores, dtype=levels.dtype), levels), dim=1)
    levels = levels.unsqueeze(-1)  # B x factors x beam x parameters-per-factor

    while num_factors > 1:
        num_factors = num_factors // 2
        beam = scores.size(-1)
        pairs = scores.view(batch, num_factors, 2, beam)
        grid = (pairs[:, :, 0, :, None] + pairs[:, :, 1, None, :]).flatten(-2)
        # Flat index order is lexicographic order, so the stable sort breaks ties by it.
        keep = torch.sort(grid, dim=-1, descending=True, stable=True).indices[:, :, :width]
        if num_factors > 1:
            keep = torch.sort(keep, dim=-1).values
        scores = grid.gather(-1, keep)
        # One gather picks both halves: rows [left, beam + right] of the pair's stacked beams.
        left = torch.div(keep, beam, rounding_mode="floor")
        halves = torch.stack((left, keep - left * beam + beam), dim=-1).flatten(-2)
        block = levels.size(-1)
        levels = levels.view(batch, num_factors, 2 * beam, block)
        levels = levels.gather(2, halves.unsqueeze(-1).expand(-1, -1, -1, block))
        levels = levels.view(batch, num_factors, keep.size(-1), 2 * block)

    levels = levels[:, 0, :num_rows, num_pad:].contiguous()
    return levels, scores[:, 0, :num_rows]


class BeamSearch(nn.Module):
    """Scripted-friendly exact beam search over the factor graph's table.

    This is the module exported to the robot (``torch.jit.script(BeamSearch(8))``). It does not
    validate its input; :func:`beam_search` does.

    Args:
        width: The beam width (the paper uses 8).

    Example:
        >>> search = torch.jit.script(BeamSearch(8))  # doctest: +SKIP
        >>> levels, log_likelihood = search(log_p_true)  # B x 8 x 48, B x 8  # doctest: +SKIP
    """

    def __init__(self, width: int = 8) -> None:
        super().__init__()
        _check_width(width)
        self.beam_width = width

    def forward(self, log_p_true: Tensor) -> tuple[Tensor, Tensor]:
        """Search a batch of tables.

        Args:
            log_p_true: ``B x P x L`` log p(phi = true | level, parameter, context), without NaN
                or ``+inf``.

        Returns:
            ``levels`` (long, ``B x R x P``) and ``log_likelihood`` (``B x R``), best first, with
            ``R = min(width, L ** P)``.
        """
        return _beam_search(log_p_true, self.beam_width)

    def extra_repr(self) -> str:
        return f"width={self.beam_width}"


def beam_search(log_p_true: Tensor, width: int = 8) -> tuple[Tensor, Tensor]:
    """The ``width`` most likely joint assignments of levels, exactly, best first.

    Ties in log-likelihood are broken by the lexicographically smaller level vector (see the
    module docstring), so the result is deterministic and the top row is the per-parameter
    ``argmax`` (lowest level among equal maxima) whenever that row's log-likelihood is finite.

    Args:
        log_p_true: ``P x L`` or ``B x P x L`` floating log p(phi = true | level, parameter,
            context), e.g. ``48 x 21``. ``-inf`` marks an impossible level; NaN and ``+inf``
            are rejected.
        width: The beam width, ``>= 1``.

    Returns:
        ``levels`` (long, ``R x P`` or ``B x R x P``) and ``log_likelihood`` (``R`` or
        ``B x R``) with ``R = min(width, L ** P)``; ``log_likelihood[r]`` is
        ``sum_p log_p_true[p, levels[r, p]]``.

    Raises:
        ValueError: On a table of the wrong rank, dtype or content, or ``width < 1``.
    """
    _check_width(width)
    batched = _check_table(log_p_true)
    table = log_p_true if batched else log_p_true.unsqueeze(0)
    levels, log_likelihood = _beam_search(table, width)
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
    """
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ValueError(f"n must be a positive int, got {n!r}")
    if not (isinstance(temperature, (int, float)) and math.isfinite(temperature)):
        raise ValueError(f"temperature must be a finite number > 0, got {temperature!r}")
    if temperature <= 0:
        raise ValueError(f"temperature must be a finite number > 0, got {temperature!r}")
    batched = _check_table(log_p_true)
    impossible = torch.isneginf(log_p_true).all(dim=-1)
    if bool(impossible.any()):
        index = tuple(int(i) for i in impossible.nonzero()[0])
        raise ValueError(f"log_p_true{list(index)} is -inf at every level; nothing to sample")
    table = log_p_true if batched else log_p_true.unsqueeze(0)
    probs = torch.softmax(table / temperature, dim=-1)
    draws = torch.multinomial(probs.flatten(0, 1), n, replacement=True, generator=generator)
    draws = draws.view(table.shape[0], table.shape[1], n).transpose(1, 2).contiguous()
    return draws if batched else draws.squeeze(0)


def _check_width(width: int) -> None:
    if isinstance(width, bool) or not isinstance(width, int) or width < 1:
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
    if bool(torch.isnan(log_p_true).any()):
        raise ValueError("log_p_true contains NaN")
    # +inf - inf is NaN: one +inf entry would make the sums undefined.
    if bool(torch.isposinf(log_p_true).any()):
        raise ValueError("log_p_true contains +inf; log-likelihoods must be < +inf")
    return log_p_true.ndim == 3
