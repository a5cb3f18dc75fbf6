"""A soak's episodes not yet recorded, through an executor (a process pool here, or Ray tasks
on a cluster), each row into the soak's record as it comes back.

However the soak ends (every episode done, Ctrl-C, SIGTERM), the workers are stopped and
every finished episode is in the folder; ``--resume`` then runs only the seeds it lacks (and
those whose episodes failed).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from arena.soak.record import SoakRecord
from arena.sweep.drain import added_rows, drain
from arena.sweep.executors import Executor
from arena.sweep.spec import LoadedSpec
from arena.sweep.worker import CellTask


@dataclass(frozen=True)
class SoakOutcome:
    ran: int
    """Episodes run in this session."""
    kept: int
    """Episodes an earlier session had recorded, not run again."""
    failed: int
    """Episodes of this session whose rows hold an error."""
    ended_by: str
    """"finished", "interrupt" or "terminate"."""
    rows: list[dict[str, Any]]
    """A row for each seed recorded, in seed order: this session's and the earlier ones'."""
    workers: int | None
    """Episodes at once (None: nothing was left to run)."""


def run_soak(
    loaded: LoadedSpec,
    record: SoakRecord,
    executor: Callable[[], Executor],
    *,
    progress: bool = True,
) -> SoakOutcome:
    """``executor``: makes the executor, called only if an episode is left to run."""
    spec = loaded.spec
    seeds = [int(cell.params["seed"]) for cell in loaded.cells]
    done = record.finished()
    tasks = [
        CellTask(cell.key, spec.sweep.cell, cell.params, spec.sweep.duration_s, loaded.code_version)
        for cell in loaded.cells
        if int(cell.params["seed"]) not in done
    ]
    before = record.rows(seeds)
    drained = drain(
        tasks, executor, record.add, record.flush, total=len(seeds), unit="episode", progress=progress
    )
    rows = record.rows(seeds)
    new = added_rows(before, rows)
    return SoakOutcome(
        len(new),
        len(seeds) - len(tasks),
        sum(row.get("error") is not None for row in new),
        drained.ended_by,
        rows,
        drained.workers,
    )
