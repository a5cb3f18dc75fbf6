"""A cell kind for the tests: its worker process dies on seed 1 (as a crash in compiled code or
the out-of-memory killer would end it), and it returns its seed otherwise."""

from __future__ import annotations

import os

from arena.sweep.cells.base import CellInput, CellKind, Figure


def run(cell: CellInput) -> dict[str, float]:
    if cell.seed == 1:
        os._exit(3)
    return {"value": float(cell.seed)}


CRASH = CellKind("crash", (Figure("value", float, "the cell's seed"),), run)
