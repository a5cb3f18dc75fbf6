"""One cell, in whatever process it lands in (a pool worker, a Ray task): its row, with its
error if it failed. A cell never raises: a failed cell is a row, and the sweep goes on."""

from __future__ import annotations

import functools
import gc
import os
import platform
import signal
import time
import traceback
from dataclasses import dataclass
from typing import Any

from arena.sweep.cells.registry import CELL_KINDS
from arena.sweep.spec import Scalar, cell_config
from arena.sweep.version import code_version

META = ("cell_key", "cell", "code_version", "worker", "wall_s", "error", "traceback")
"""The columns every row has besides its parameters and figures."""


@dataclass(frozen=True)
class CellTask:
    key: str
    cell: str
    params: dict[str, Scalar]
    duration_s: float
    code_version: str
    """The sweep's code version; a worker running other code refuses the cell."""


def ignore_interrupts() -> None:
    """A pool worker's initializer: Ctrl-C is the sweep's to handle (it stops the workers), not
    each worker's, which would die mid-cell with a traceback; SIGTERM (the sweep stopping a
    worker) ends the worker at once, whatever handler the parent had."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


@functools.cache
def prepare_cells(cell: str) -> None:
    """Import and load compiled code for ``cell`` cells, once per process (a forked worker
    inherits its parent's having done it)."""
    CELL_KINDS.load(cell).prepare()


def failed_row(task: CellTask, error: str) -> dict[str, Any]:
    """The row of a cell that did not come back from its worker (the process died)."""
    row: dict[str, Any] = dict(task.params)
    row.update(cell_key=task.key, cell=task.cell, code_version=task.code_version, error=error)
    return row


def run_cell(task: CellTask) -> dict[str, Any]:
    from arena.sweep.cells.base import CellInput

    prepare_cells(task.cell)
    started = time.perf_counter()
    kind = CELL_KINDS.load(task.cell)
    row: dict[str, Any] = {name: None for name in kind.figure_names()}
    row.update(task.params)
    row.update(
        cell_key=task.key,
        cell=task.cell,
        code_version=code_version(),
        worker=f"{platform.node()}:{os.getpid()}",
        error=None,
        traceback=None,
    )
    try:  # every failure becomes the row's error: the sweep goes on
        if code_version() != task.code_version:
            raise RuntimeError(
                f"this worker runs code {code_version()}, the sweep {task.code_version}: "
                "install the same microbot-arena on every node"
            )
        config = cell_config(task.params)
        cell = CellInput(
            config=config,
            feedback=str(task.params["feedback"]),
            seed=int(task.params["seed"]),
            duration_s=task.duration_s,
        )
        figures = kind.run(cell)
        if set(figures) != set(kind.figure_names()):
            raise RuntimeError(
                f"{task.cell} cell returned figures {sorted(figures)}, declared {kind.figure_names()}"
            )
        row.update(figures)
    except Exception as exc:
        row["error"] = f"{type(exc).__name__}: {exc}"
        row["traceback"] = traceback.format_exc(limit=8)
    row["wall_s"] = time.perf_counter() - started
    # A mission's parts refer to each other (the bus's subscribers, the physics' callbacks),
    # so it ends as a cycle the collector frees only when it gets round to it, and its
    # records, its twin and the physics' own memory with it: a soak's worker grew by some
    # 50 MB a cell, to 6 GB. Each cell's leftovers go before the next cell starts.
    gc.collect()
    return row
