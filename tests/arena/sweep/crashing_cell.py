"""Cell kinds for the tests: one whose worker process dies on seed 1 (as a crash in compiled code
or the out-of-memory killer would end it) and returns its seed otherwise; one in place of the
soak's whose episode raises."""

from __future__ import annotations

import os

from arena.sweep.cells.base import CellInput, CellKind, Figure


def run(cell: CellInput) -> dict[str, float]:
    if cell.seed == 1:
        os._exit(3)
    return {"value": float(cell.seed)}


CRASH = CellKind("crash", (Figure("value", float, "the cell's seed"),), run)


def blow_up(cell: CellInput) -> dict[str, float]:
    raise RuntimeError("the episode blew up")


def _soak() -> CellKind:
    from arena.sweep.cells.soak import SOAK

    return CellKind("soak", SOAK.figures, blow_up)


RAISING_SOAK = _soak()
