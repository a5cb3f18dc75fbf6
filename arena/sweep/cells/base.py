"""What a kind of cell is: the figures its row holds and the function that computes them.

A kind's module is imported by the spec checker (to learn its figures), so it
imports its heavy libraries inside ``run`` and ``prepare``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from stack.config.schema import ArenaConfig


@dataclass(frozen=True)
class Figure:
    name: str
    kind: type
    """bool, int, float or str: the column's type in the table."""
    description: str


@dataclass(frozen=True)
class CellInput:
    config: ArenaConfig
    """The scenario's config with the cell's parameters applied."""
    feedback: str
    """"truth" or "camera": how the stack sees the table."""
    seed: int
    duration_s: float
    """Mission cells: give up after this much simulated time."""


@dataclass(frozen=True)
class CellKind:
    name: str
    figures: tuple[Figure, ...]
    run: Callable[[CellInput], dict[str, Any]]
    """The cell's figures, a value (or None) for every name of ``figures``."""
    prepare: Callable[[], None] = field(default=lambda: None)
    """Import and load compiled code once per process, before the first cell (a local pool's
    workers call it as they start, so cells find it warm)."""

    def figure_names(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.figures)
