"""Rows from an executor into their table as they come back: the loop a sweep and a soak
share.

However it ends (every task done, Ctrl-C, SIGTERM), the workers are stopped and every row
that came back is flushed to the table, so a ``--resume`` runs only what is missing.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

from arena.sweep.executors import Executor
from arena.sweep.worker import CellTask
from run.signals import Terminated, sigterm_raises


@dataclass(frozen=True)
class Drained:
    """How a drain ended (what it ran is counted from the table it filled, :func:`added_rows`)."""

    ended_by: str
    """"finished", "interrupt" or "terminate"."""
    workers: int | None
    """Tasks at once (None: nothing was left to run, no executor was made)."""
    where: str | None
    """Where they ran (:attr:`arena.sweep.executors.Executor.where`; None: nowhere)."""


def drain(
    tasks: list[CellTask],
    executor: Callable[[], Executor],
    add: Callable[[dict[str, Any]], None],
    flush: Callable[[], None],
    *,
    total: int,
    unit: str,
    progress: bool = True,
) -> Drained:
    """Run ``tasks`` on ``executor()`` (made only if a task is left), each row to ``add``;
    ``total``: the tasks of the whole job, done ones included (the progress bar's length)."""
    from tqdm import tqdm

    failed = 0
    ended_by = "finished"
    pool: Executor | None = None
    with sigterm_raises():
        try:
            if tasks:
                pool = executor()
                with tqdm(
                    total=total,
                    initial=total - len(tasks),
                    unit=unit,
                    disable=not progress,
                    dynamic_ncols=True,
                ) as bar:
                    bar.set_postfix(failed=0)
                    for row in pool.results(tasks):
                        add(row)
                        failed += row.get("error") is not None
                        bar.set_postfix(failed=failed, refresh=False)
                        bar.update(1)
        except KeyboardInterrupt:
            ended_by = "interrupt"
        except Terminated:
            ended_by = "terminate"
        finally:
            if pool is not None:
                pool.close()
            flush()
    if pool is None:
        return Drained(ended_by, None, None)
    return Drained(ended_by, pool.workers, pool.where)


def added_rows(before: Iterable[dict[str, Any]], now: Iterable[dict[str, Any]]) -> list[dict[str, Any]]:
    """The rows of ``now`` that were not in ``before`` (the same row objects): what a drain
    ran, counted from the table it filled rather than by the drain, since a signal can land
    between a row's reaching the table (and the disk: its first row is written as it comes)
    and any count kept beside it."""
    kept = {id(row) for row in before}
    return [row for row in now if id(row) not in kept]
