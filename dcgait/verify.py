"""Verification: candidate gaits rolled out, the best median kept (the paper's last step).

:func:`verify` rolls every candidate out under the same seeds; :func:`screen` does it in two
rounds (every candidate on a few seeds, the best few on more), for more proposals than one
round affords on the same budget. Both take any :class:`dcgait.evaluators.Evaluator`.
"""

from __future__ import annotations

import statistics

import torch
from torch import Tensor

from ._checks import is_int

__all__ = ["SCREEN_KEYS", "check_screen_budget", "median_reward", "screen", "verify"]


def verify(params: Tensor, morphology, terrain, evaluator, seeds: list[int]):
    """The paper's verification: every candidate rolled out under every seed.

    Args:
        params: ``R x 48`` candidates.
        seeds: ``S`` rollout seeds, the same for every candidate.

    Returns:
        ``(results, best)``: ``R`` lists of ``S`` :class:`dcgait.sim.RolloutResult`, and the
        index of the candidate with the highest median reward (the first among equals).
    """
    n, s = params.shape[0], len(seeds)
    flat = evaluator.evaluate(morphology, terrain, params.repeat_interleave(s, dim=0),
                              list(seeds) * n)
    results = [flat[i * s:(i + 1) * s] for i in range(n)]
    medians = [median_reward(rs) for rs in results]
    return results, medians.index(max(medians))


def screen(params: Tensor, morphology, terrain, evaluator, screen_seeds: list[int],
           confirm_seeds: list[int], keep: int, incumbent: int | None = None,
           paired: bool = False):
    """Verification in two rounds, for more candidates than one round affords.

    Every candidate is rolled out under ``screen_seeds``; the ``keep`` best medians are rolled
    out under ``confirm_seeds`` as well, and the kept candidate is the best median over all of
    its rollouts. With the paper's budget (8 x 8 = 64 rollouts) it judges 16 candidates on 2
    rollouts and the 4 best on 8 more: twice as many proposals, and the one kept is still
    judged on 10 rollouts, so one lucky rollout does not pick it.

    Args:
        params: ``R x 48`` candidates.
        screen_seeds, confirm_seeds: disjoint seed lists, the same for every candidate.
        keep: how many candidates reach the second round, ``1 <= keep <= R``.
        incumbent: a candidate that reaches the second round whatever its screening (the
            gait the robot would run without this search, e.g. the nearest library gait), in
            place of the last of the ``keep`` best. With one, the kept candidate is the best
            median over the confirmation rollouts alone, the incumbent among equals: the
            screening chose the others for their luck on its seeds, so a challenger replaces
            the incumbent only by beating it on rollouts that did not select it.
        paired: with an incumbent, a challenger must also beat it seed by seed: its paired
            differences over the confirmation seeds positive by a one-sided Wilcoxon
            signed-rank test at 0.05 (scipy), not its median alone.

    Returns:
        ``(results, best)``: per candidate the list of its rollouts (screening, then for the
        ``keep`` confirmed ones the confirmation), and the kept candidate's index.
    """
    if not is_int(keep) or not 1 <= keep <= len(params):
        raise ValueError(f"keep={keep!r}: need an integer in [1, {len(params)}] (the number "
                         f"of candidates)")
    if not screen_seeds:
        raise ValueError("screen_seeds is empty: every candidate needs at least one screening "
                         "rollout")
    if set(screen_seeds) & set(confirm_seeds):
        raise ValueError("screen_seeds and confirm_seeds overlap; confirmation needs rollouts "
                         "the screening did not choose by")
    if incumbent is not None and (not is_int(incumbent) or not 0 <= incumbent < len(params)):
        raise ValueError(f"incumbent={incumbent!r}: need a candidate index in [0, "
                         f"{len(params) - 1}]")
    if incumbent is not None and not confirm_seeds:
        raise ValueError("incumbent without confirm_seeds: a challenger would replace it on "
                         "the rollouts that chose the challenger")
    results, _ = verify(params, morphology, terrain, evaluator, screen_seeds)
    medians = torch.tensor([median_reward(rs) for rs in results])
    # a stable sort: among equal medians the earlier candidate (a beam before a draw) goes on
    order = torch.sort(-medians, stable=True).indices.tolist()
    if incumbent is None:
        finalists = order[:keep]
    else:
        finalists = [incumbent, *[i for i in order if i != incumbent][:keep - 1]]
    if confirm_seeds:
        confirmed, _ = verify(params[finalists], morphology, terrain, evaluator,
                              confirm_seeds)
        for index, rs in zip(finalists, confirmed):
            results[index] = [*results[index], *rs]
    judged = len(screen_seeds) if incumbent is not None else 0
    if incumbent is not None and paired:
        finalists = [incumbent, *[i for i in finalists[1:] if _beats(
            results[i][judged:], results[incumbent][judged:])]]
    best = max(finalists, key=lambda i: (median_reward(results[i][judged:]),
                                         -finalists.index(i)))
    return results, best


def _beats(challenger, incumbent, alpha: float = 0.05) -> bool:
    """Whether the challenger's rollouts beat the incumbent's on the same seeds: a one-sided
    Wilcoxon signed-rank test of the paired differences at ``alpha``."""
    from scipy.stats import wilcoxon

    differences = [c.reward - i.reward for c, i in zip(challenger, incumbent, strict=True)]
    if not any(differences):
        return False
    return float(wilcoxon(differences, alternative="greater").pvalue) < alpha


SCREEN_KEYS = ("proposals", "screen_rollouts", "keep")


def check_screen_budget(budget: dict, where: str) -> dict:
    """Validate a ``{proposals, screen_rollouts, keep}`` setting of :func:`screen`; an empty
    one (screening off) passes. Raises ``ValueError`` naming ``where`` and the key."""
    if not budget:
        return budget
    if set(budget) != set(SCREEN_KEYS):
        raise ValueError(f"{where}: expected keys {', '.join(SCREEN_KEYS)}, got "
                         f"{', '.join(sorted(budget))}")
    for key in SCREEN_KEYS:
        value = budget[key]
        if not is_int(value) or value < 1:
            raise ValueError(f"{where}.{key}={value!r}: need an integer >= 1")
    if budget["keep"] > budget["proposals"]:
        raise ValueError(f"{where}.keep={budget['keep']} is more than "
                         f"{where}.proposals={budget['proposals']}")
    return budget


def median_reward(results) -> float:
    """Median eq.-4 reward of one candidate's rollouts (the mean of the middle two if even)."""
    return float(statistics.median(r.reward for r in results))
