"""Every seed a study draws, derived from the study's one base seed.

A study (:class:`dcgait.studies.paper.PaperStudy`,
:class:`dcgait.studies.beyond.BeyondStudy`) is configured with one ``seed``; the rollout
seeds and generator seeds of its parts are fixed offsets from it, kept here so that no two
parts share a seed by accident and a reader sees them at once:

=================  ===========================  =============================================
part               seeds                        drawn by
=================  ===========================  =============================================
protocol           ``base + i``                 choosing among a method's candidates
screen             ``base + 100 + i``           the first round of the screened methods
fresh              ``base + 200 + i``           every reported figure: the kept gait again
held-out contexts  generator ``base + 300``     random proposals, leave one context out
efficiency         ``base + 500 + i``           the sample-efficiency traces
transfer           ``base + 600 + i``           every library gait in every library context
efficiency draws   generator ``base + 7``       their proposals
unseen robots      generator ``base + 77 + k``  random proposals, leave one morphology out
cell               generator ``base + 1000 c + m``  a method's proposals in cell ``c``
=================  ===========================  =============================================

GA runs and the library's re-selection use their own ranges (:mod:`dcgait.plans`), and
the studies' base seeds (1,000,000 for the paper's, 2,000,000 for the beyond one) are apart
from both; repertoire builds use 50,000,000 and up, and judging their elites 59,000,000 and
up (:mod:`dcgait.repertoire`).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch


@dataclass(frozen=True)
class SeedPlan:
    """The seeds of one study, from its ``base`` seed."""

    base: int

    def protocol(self, n: int) -> list[int]:
        """Rollout seeds that choose among a method's candidates."""
        return [self.base + i for i in range(n)]

    def screen(self, n: int) -> list[int]:
        """Rollout seeds of the screened methods' first round."""
        return [self.base + 100 + i for i in range(n)]

    def fresh(self, n: int) -> list[int]:
        """Rollout seeds no choice saw: every reported figure."""
        return [self.base + 200 + i for i in range(n)]

    def efficiency(self, n: int) -> list[int]:
        """Rollout seeds of the sample-efficiency traces."""
        return [self.base + 500 + i for i in range(n)]

    def transfer(self, n: int) -> list[int]:
        """Rollout seeds of the library's cross-evaluation (:mod:`dcgait.transfer`)."""
        return [self.base + 600 + i for i in range(n)]

    def efficiency_generator(self) -> torch.Generator:
        """The generator of the sample-efficiency traces' proposals."""
        return torch.Generator().manual_seed(self.base + 7)

    def held_out_context_generator(self) -> torch.Generator:
        """The generator of random proposals for a held-out context."""
        return torch.Generator().manual_seed(self.base + 300)

    def held_out_robot_generator(self, height_index: int) -> torch.Generator:
        """The generator of random proposals for a held-out robot at its ``height_index``."""
        return torch.Generator().manual_seed(self.base + 77 + height_index)

    def cell_generator(self, cell: int, method: int) -> torch.Generator:
        """The generator of the ``method``-th method's proposals in cell ``cell``."""
        return torch.Generator().manual_seed(self.base + 1000 * cell + method)
