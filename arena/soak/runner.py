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
from arena.sweep.executors import Executor
from arena.sweep.spec import LoadedSpec
from arena.sweep.worker import CellTask
from run.signals import Terminated, sigterm_raises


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
    from tqdm import tqdm

    spec = loaded.spec
    seeds = [int(cell.params["seed"]) for cell in loaded.cells]
    done = record.finished()
    tasks = [
        CellTask(cell.key, spec.sweep.cell, cell.params, spec.sweep.duration_s, loaded.code_version)
        for cell in loaded.cells
        if int(cell.params["seed"]) not in done
    ]
    ran = failed = 0
    ended_by = "finished"
    pool: Executor | None = None
    with sigterm_raises():
        try:
            if tasks:
                pool = executor()
                with tqdm(
                    total=len(seeds),
                    initial=len(seeds) - len(tasks),
                    unit="episode",
                    disable=not progress,
                    dynamic_ncols=True,
                ) as bar:
                    for row in pool.results(tasks):
                        record.add(row)
                        ran += 1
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
            record.flush()
    return SoakOutcome(
        ran,
        len(seeds) - len(tasks),
        failed,
        ended_by,
        record.rows(seeds),
        None if pool is None else pool.workers,
    )
