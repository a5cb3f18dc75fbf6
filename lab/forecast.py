"""When each queued job should start, and how many jobs go before it, on the tables that
serve the queue: the server's own runner and every worker heard from lately.

The forecast plays the queue forward as the tables take from it (:meth:`lab.queue.JobQueue.
claim`): the table free first takes the first queued job it serves (one that asked for no
table, or for its table), and is busy for that job's expected time (:meth:`lab.jobs.Job.
expected_s`); an active job keeps its table busy for what is left of its own. A job no
table serves (it asked for a table no worker has come from) gets no estimate, and the
reason it waits.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from lab.jobs import Forecast, Job


@dataclass(frozen=True)
class Table:
    """One taker of jobs: a worker, or the server's own runner (``worker`` None)."""

    name: str
    """The table it serves (:func:`lab.job.table_name`)."""
    worker: str | None = None


def forecast(
    active: Sequence[Job], queued: Sequence[Job], tables: Sequence[Table], limit_s: float, now: float
) -> dict[str, Forecast]:
    """Every queued job's :class:`Forecast`, ``queued`` in the order the queue hands them out
    (:meth:`lab.queue.JobQueue.line`), each job's time at most the job limit ``limit_s``."""
    free = [now] * len(tables)
    """When each table should be free [s]."""
    handed: list[tuple[str, int]] = []
    """(job, table) in the order the tables hold or take them."""
    for job in active:
        k = next((k for k, table in enumerate(tables) if table.worker == job.worker), None)
        if k is not None:  # (a job whose worker is no longer heard from holds no table)
            free[k] = max(free[k], (job.started_s or now) + job.expected_s(limit_s))
            handed.append((job.id, k))
    waiting = list(queued)
    starts: dict[str, float] = {}
    open_tables = set(range(len(tables)))
    while waiting and open_tables:
        k = min(open_tables, key=lambda i: (free[i], i))
        taken = next((j for j in waiting if serves(tables[k], j)), None)
        if taken is None:  # nothing left that it serves: the others take the rest
            open_tables.discard(k)
            continue
        waiting.remove(taken)
        starts[taken.id] = free[k]
        handed.append((taken.id, k))
        free[k] += taken.expected_s(limit_s)
    place = {job_id: n for n, (job_id, _) in enumerate(handed)}
    out = {}
    for n, job in enumerate(queued):
        takers = {k for k, table in enumerate(tables) if serves(table, job)}
        if job.id in starts:
            ahead = sum(1 for job_id, k in handed[: place[job.id]] if k in takers)
            out[job.id] = Forecast(ahead, round(max(0.0, starts[job.id] - now), 1))
        else:
            ahead = sum(1 for other in queued[:n] if other.table_name in (None, job.table_name))
            out[job.id] = Forecast(ahead, None, _unserved(job, tables))
    return out


def serves(table: Table, job: Job) -> bool:
    """Whether ``table`` may take ``job`` (it asked for no table, or for this one)."""
    return job.table_name is None or job.table_name == table.name


def _unserved(job: Job, tables: Sequence[Table]) -> str:
    if not tables:
        return "no table takes jobs from this lab yet: its server runs none, and no worker has asked for one"
    served = ", ".join(sorted({t.name for t in tables}))
    return f"no worker of table {job.table_name} has asked for work lately (tables served: {served})"
