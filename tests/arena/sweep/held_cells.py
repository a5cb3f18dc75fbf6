"""A cell kind for the tests of a sweep stopped by a signal: ``python -m
tests.arena.sweep.held_cells ARGS`` is ``arena ARGS`` with kind "held" registered, whose cell
of seed 0 returns at once and whose every other cell is held until the sweep stops its worker,
held as an episode holds (:func:`run.script.drive`): SIGTERM raises in it, so a worker told
to stop with SIGTERM would go on to the next cell queued for it.
So when seed 0's row is in the table, every other cell is running or waiting: a signal then
finds exactly one row finished. :data:`QUICK` (the same kind, every cell at once) takes its
place in the process that resumes the sweep."""

from __future__ import annotations

import sys
import threading

from arena.sweep.cells.base import CellInput, CellKind, Figure

FIGURES = (Figure("value", float, "the cell's seed"),)
HELD_S = 600.0
"""The longest a held cell waits for its worker to be stopped (longer than any test's timeout)."""


def quick(cell: CellInput) -> dict[str, float]:
    return {"value": float(cell.seed)}


def held(cell: CellInput) -> dict[str, float]:
    from run.signals import sigterm_raises

    if cell.seed:
        with sigterm_raises():
            threading.Event().wait(HELD_S)  # set by nothing: the worker is stopped while it waits
        raise RuntimeError(f"seed {cell.seed}: held {HELD_S} s, and the sweep never stopped")
    return quick(cell)


HELD = CellKind("held", FIGURES, held)
QUICK = CellKind("held", FIGURES, quick)

if __name__ == "__main__":
    from arena.cli import main
    from arena.sweep.cells.registry import CELL_KINDS

    CELL_KINDS.add("held", "tests.arena.sweep.held_cells:HELD")
    sys.exit(main(sys.argv[1:]))
