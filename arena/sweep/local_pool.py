"""Cells in a pool of processes on this machine, one per core by default.

Workers are forked from a forkserver (:mod:`stack.worker_processes`), never
from the sweep's own process and its threads; the server imports the cell
kind's module first, and each worker loads the cell kind's libraries and
compiled code as it starts, so cells find them warm. A worker that dies (a crash in compiled
code, the kernel's out-of-memory killer) breaks the pool: the cells that were
in it run again, one at a time, and a cell that breaks a pool it is alone in
gets a row saying so.
"""

from __future__ import annotations

import os
from collections import deque
from collections.abc import Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from arena.sweep.cells.registry import CELL_KINDS
from arena.sweep.worker import CellTask, failed_row, ignore_interrupts, prepare_cells, run_cell
from stack.worker_processes import clean_context

PRELOAD = ("arena.sweep.worker",)
"""What the forkserver imports before it forks a cell's worker (besides the cell's module)."""


class LocalPool:
    def __init__(self, cell: str, workers: int | None = None, address: str | None = None) -> None:
        if address:
            raise ValueError("a local pool has no address (that is for --ray)")
        self.workers = workers or os.cpu_count() or 1
        self.where = f"a local pool of {self.workers} workers"
        self.cell = cell
        self._pool: ProcessPoolExecutor | None = None
        self._in_flight: dict[Future, CellTask] = {}

    def _executor(self) -> ProcessPoolExecutor:
        if self._pool is None:
            entry = CELL_KINDS.path(self.cell)
            self._pool = ProcessPoolExecutor(
                max_workers=self.workers,
                mp_context=clean_context(preload=[*PRELOAD, entry.partition(":")[0]]),
                initializer=start_worker,
                initargs=(self.cell, entry),
            )
        return self._pool

    def results(self, tasks: Iterable[CellTask]) -> Iterator[dict[str, Any]]:
        queue = deque(tasks)
        suspects: deque[CellTask] = deque()  # were in a pool when it broke: each runs alone
        in_flight = self._in_flight
        solo = False
        while queue or suspects or in_flight:
            if suspects:
                if not in_flight:
                    task = suspects.popleft()
                    in_flight[self._executor().submit(run_cell, task)] = task
                    solo = True
            else:
                solo = False
                while queue and len(in_flight) < 2 * self.workers:
                    task = queue.popleft()
                    in_flight[self._executor().submit(run_cell, task)] = task
            done, _ = wait(in_flight, return_when=FIRST_COMPLETED)
            broken = []
            for future in done:
                task = in_flight.pop(future)
                try:
                    yield future.result()
                except BrokenProcessPool:
                    broken.append(task)
            if broken:  # every cell still in the broken pool fails with it
                broken += in_flight.values()
                in_flight.clear()
                self.close()
                if solo:
                    yield failed_row(broken[0], "the worker process died while running this cell")
                else:
                    suspects.extend(broken)

    def close(self) -> None:
        if self._pool is None:
            return
        if self._in_flight:
            # The pool's own shutdown waits for running cells (a mission may take minutes);
            # stopping early means stopping them, with SIGKILL: a cell's run turns SIGTERM into
            # its own ending (run.script.drive), and the worker would go on to the next cell
            # queued for it. A twin cell has nothing to tidy; its row is run again on resume.
            for process in list((getattr(self._pool, "_processes", None) or {}).values()):
                process.kill()
            self._in_flight.clear()
        self._pool.shutdown(wait=True, cancel_futures=True)
        self._pool = None


def start_worker(cell: str, entry: str) -> None:
    """A pool worker's initializer: interrupts are the sweep's; the cell kind is the one the
    sweep's process has under that name (registered or replaced there at run time, perhaps),
    and its code is loaded before the first cell, not in it."""
    ignore_interrupts()
    CELL_KINDS.add(cell, entry, replace=True)
    prepare_cells(cell)
