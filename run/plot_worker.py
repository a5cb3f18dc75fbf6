"""A run's plots, drawn in a process of its own beside the run.

Drawn by the run's process after the loop, matplotlib's import and the five
figures of a four-robot twin run took 1.3 s, a third of the loop. The worker
starts with the command and imports matplotlib while the run sets up (that part
of a run uses one core); each robot's plot is drawn when the robot is done (its
run until then) while the others drive, and what is left at the end (the last
robots, the table) while the run's process writes the CSVs. Whatever the worker
fails to draw (it broke, it was never started) is drawn in the run's process:
the plots are never lost. A worker whose run's process is gone (killed, or ended without
closing it) ends too: its queue's pipe, whose writing end it holds itself, would keep it
waiting for ever.

The worker is forked from the process's forkserver (:mod:`stack.worker_processes`), which
imports matplotlib and the stack once for every run a process opens: spawned, each run's
worker paid 0.9 s of a core to import them again. The forkserver is its parent, so the
worker watches the run's process itself (a pidfd, where Linux has one).
"""

from __future__ import annotations

import logging
import os
import select
import signal
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future, ProcessPoolExecutor
from pathlib import Path
from typing import Any

from run.plot_data import TablePlot, draw_robot, draw_table, robot_series
from stack.runtime.records import RunRecords
from stack.worker_processes import clean_context

log = logging.getLogger(__name__)

Job = tuple[Callable[..., None], tuple[Any, ...]]

PRELOAD = ("run.plots",)
"""What the forkserver imports before it forks the worker (matplotlib, and with it the
stack's modules every worker of the process needs)."""


class PlotWorker:
    def __init__(self) -> None:
        self._pool = ProcessPoolExecutor(
            max_workers=1, mp_context=clean_context(PRELOAD), initializer=_ready, initargs=(os.getpid(),)
        )
        self._pool.submit(_started)  # the process starts (and imports matplotlib) now
        self._drawing: list[tuple[Future[None] | None, Job]] = []
        self.robots: set[int] = set()
        """The robots whose plots are drawn or being drawn."""

    def robot(self, out: Path, records: RunRecords, robot_id: int) -> None:
        """Draw a robot's plot of its run so far."""
        self.robots.add(robot_id)
        self._submit((draw_robot, (out / f"robot_{robot_id}.png", robot_id, robot_series(records, robot_id))))

    def finish(self, out: Path, records: RunRecords, table: TablePlot) -> None:
        """Draw the plots of the robots not drawn yet and the table's (:meth:`wait` for them)."""
        for rid in records.robots():
            if rid not in self.robots:
                self.robot(out, records, rid)
        self._submit((draw_table, (out / "table.png", table)))

    def wait(self) -> None:
        """Wait for every plot asked for; draw here any the worker did not."""
        for future, (job, args) in self._drawing:
            try:
                if future is None:
                    raise RuntimeError("the plot worker is not running")
                future.result()
            except Exception as exc:  # noqa: BLE001  (drawn here instead, whatever broke there)
                log.warning("the plot worker failed (%s): drawing %s here", exc, args[0].name)
                job(*args)
        self._drawing.clear()

    @property
    def pids(self) -> list[int]:
        """The worker's process id (none before it has started or once it is closed)."""
        return [process.pid for process in (self._pool._processes or {}).values() if process.pid]

    def close(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)

    def _submit(self, job: Job) -> None:
        try:
            future: Future[None] | None = self._pool.submit(job[0], *job[1])
        except RuntimeError:  # a broken or shut-down pool: drawn here at the end
            future = None
        self._drawing.append((future, job))


ORPHAN_CHECK_S = 1.0
"""How often the worker looks for its run's process where it has no pidfd for it [s]."""


def _ready(run_pid: int) -> None:
    """The worker's start: Ctrl-C is for the run's process (which stops the robots and then
    writes the results, these plots among them); the worker ends once that process is gone;
    matplotlib is imported now, unless the forkserver had."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_end_when_gone, args=(run_pid,), name="plot-orphan", daemon=True).start()
    import run.plots  # noqa: F401


def _end_when_gone(run_pid: int) -> None:
    """End the worker once the run's process ``run_pid`` has ended."""
    try:
        watched = os.pidfd_open(run_pid)
    except ProcessLookupError:
        os._exit(0)
    except (AttributeError, OSError):  # no pidfd here: ask for the process now and then
        while _alive(run_pid):
            time.sleep(ORPHAN_CHECK_S)
        os._exit(0)
    select.select([watched], [], [])  # readable once the process has ended
    os._exit(0)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except (ProcessLookupError, PermissionError):  # gone, or another user's took the number
        return False
    return True


def _started() -> None:
    return None
