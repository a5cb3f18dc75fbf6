"""The kinds of cell, keyed by the name a sweep spec's ``sweep.cell`` gives."""

from __future__ import annotations

from typing import TYPE_CHECKING

from stack.registry import Registry

if TYPE_CHECKING:
    from arena.sweep.cells.base import CellKind

CELL_KINDS: Registry[CellKind] = Registry(
    "cell kind",
    {
        "plan": "arena.sweep.cells.plan:PLAN",
        "mission": "arena.sweep.cells.mission:MISSION",
        "soak": "arena.sweep.cells.soak:SOAK",
    },
)
