"""The methods a study compares, as registered proposers: a cell in, candidate gaits out.

A study (:class:`dcgait.studies.paper.PaperStudy`,
:class:`dcgait.studies.beyond.BeyondStudy`) keeps one :class:`Proposers` registry. Each
entry names a method, gives its label for tables and plots, says whether its candidates are
screened (two rounds, :func:`dcgait.verify.screen`) rather than verified in one, and proposes
``n x 48`` parameter sets for a :class:`Cell`. A new baseline is one registered function;
nothing parses method names.

Example:
    >>> registry = Proposers("demo")
    >>> @registry.register("zeros", "all zeros")
    ... def _zeros(study, cell, generator):
    ...     return torch.zeros(1, 48, dtype=torch.float64)
    >>> registry.label("zeros"), registry.propose("zeros", None, Cell(None, 0.0), None).shape
    ('all zeros', torch.Size([1, 48]))
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

import torch

__all__ = ["Cell", "Proposer", "Proposers"]


@dataclass(frozen=True)
class Cell:
    """Where a method proposes: a robot (:class:`~dcgait.robot.Morphology`) and an obstacle
    height in metres; ``base``, for a robot with a failed joint, the intact preset it came
    from."""

    robot: Any
    height: float
    base: Any = None


@dataclass(frozen=True)
class Proposer:
    """One method: ``propose(study, cell, generator)`` returns ``n x 48`` candidates."""

    name: str
    label: str
    propose: Callable[[Any, Cell, torch.Generator], torch.Tensor]
    screened: bool = False


class Proposers:
    """A study's methods, in registration order."""

    def __init__(self, study: str) -> None:
        self.study = study
        self._entries: dict[str, Proposer] = {}

    def register(self, name: str, label: str, screened: bool = False):
        """Decorator: register ``propose(study, cell, generator)`` as method ``name``."""
        if name in self._entries:
            raise ValueError(f"{self.study}: method {name!r} is registered twice")

        def add(propose):
            self._entries[name] = Proposer(name, label, propose, screened)
            return propose
        return add

    def __getitem__(self, name: str) -> Proposer:
        if name not in self._entries:
            raise ValueError(f"method={name!r}: the {self.study} study knows "
                             f"{', '.join(self._entries)}")
        return self._entries[name]

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def __iter__(self) -> Iterator[str]:
        return iter(self._entries)

    def label(self, name: str) -> str:
        return self[name].label

    def labels(self) -> dict[str, str]:
        """Every method's label, in registration order."""
        return {name: p.label for name, p in self._entries.items()}

    def propose(self, name: str, study, cell: Cell, generator: torch.Generator
                ) -> torch.Tensor:
        """Method ``name``'s candidates for ``cell``, ``n x 48``."""
        return self[name].propose(study, cell, generator)
