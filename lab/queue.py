"""The lab's queue of jobs, durable: one SQLite file in the server's state folder, every change
of a job's state one committed transaction. A server killed at any moment loses no job; on
its restart a job that was checking or running is queued again (once), or ends in ``error``
as "interrupted" when it had already been interrupted before.

States: queued -> checking -> running -> done | failed | error; cancelled from any but the
final ones. An end says whose fault it was: ``failed`` is the program's (its verdict, its
log), ``error`` the lab's (a job the lab failed to run is queued again once, then reported).
Each job keeps when it entered its state and why (the reason a person reads).

Fair share: the next job is taken round-robin across users (start-time fair queueing with
equal shares: each job is tagged, when it is submitted, one past the later of its user's
last queued tag and the tag last taken, and the smallest tag goes first), an admin's jobs
before everyone else's; a user (not an admin) may have :attr:`FairShare.max_queued` jobs
waiting and submit :attr:`FairShare.per_minute` a minute (:class:`QueueRefused` otherwise).
"""

from __future__ import annotations

import os
import secrets
import sqlite3
import time
import uuid
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from pathlib import Path

from lab.jobs import Job
from lab.results import keep_private

STATES = ("queued", "checking", "running", "done", "failed", "error", "cancelled")
ACTIVE = ("checking", "running")
FINAL = ("done", "failed", "error", "cancelled")
MAX_ATTEMPTS = 2
"""A job the lab failed to run (its server killed under it, its process ended without a
verdict) this many times ends in ``error``."""
_SCHEMA = """
CREATE TABLE IF NOT EXISTS jobs (
    id TEXT PRIMARY KEY,
    user TEXT NOT NULL,
    program TEXT NOT NULL,
    scenario TEXT NOT NULL,
    options TEXT NOT NULL,
    state TEXT NOT NULL,
    reason TEXT NOT NULL DEFAULT '',
    submitted_s REAL NOT NULL,
    state_s REAL NOT NULL,
    started_s REAL,
    ended_s REAL,
    attempts INTEGER NOT NULL DEFAULT 0,
    cancel_asked INTEGER NOT NULL DEFAULT 0,
    seq INTEGER NOT NULL
);
CREATE INDEX IF NOT EXISTS jobs_by_state ON jobs (state, seq);
CREATE TABLE IF NOT EXISTS clock (id INTEGER PRIMARY KEY CHECK (id = 0), tag INTEGER NOT NULL);
INSERT OR IGNORE INTO clock VALUES (0, 0);
"""
_ADDED = {
    "scenario_toml": "TEXT",
    "priority": "INTEGER NOT NULL DEFAULT 0",
    "tag": "INTEGER NOT NULL DEFAULT 0",
    "table_name": "TEXT",
    "worker": "TEXT",
    "lease": "TEXT",
    "lease_until_s": "REAL",
}
"""Columns a queue made before fair share (and before workers) lacks, added on opening it."""
_ORDER = "priority DESC, tag, seq"
"""The order queued jobs are taken in."""


def new_job_id() -> str:
    return uuid.uuid4().hex[:12]


class QueueRefused(Exception):
    """A submission the queue does not take from its user now (HTTP 429); the message says why."""


@dataclass(frozen=True)
class FairShare:
    max_queued: int = 20
    """Jobs a user may have waiting at once."""
    per_minute: int = 20
    """Submissions a user may make in any 60 s."""


class JobQueue:
    def __init__(self, path: Path, clock: Callable[[], float] = time.time) -> None:
        self.path = path
        self.clock = clock
        """Unix time [s]: every time the queue records, and what leases lapse by (a test's
        own clock drives them)."""
        keep_private(path)
        with self._db() as db:
            db.execute("PRAGMA journal_mode=WAL")  # kept in the file: once is enough
            db.executescript(_SCHEMA)
            have = {row["name"] for row in db.execute("PRAGMA table_info(jobs)")}
            for column, kind in _ADDED.items():
                if column not in have:
                    db.execute(f"ALTER TABLE jobs ADD COLUMN {column} {kind}")

    @contextmanager
    def _db(self) -> Iterator[sqlite3.Connection]:
        """One connection per use, committed on leaving (SQLite's own locking keeps the
        server's threads and the job processes apart)."""
        db = sqlite3.connect(self.path, timeout=30.0, isolation_level="IMMEDIATE")
        db.row_factory = sqlite3.Row
        db.execute("PRAGMA synchronous=FULL")
        try:
            yield db
            db.commit()
        except BaseException:
            db.rollback()
            raise
        finally:
            db.close()

    # -------------------------------------------------------------- writes
    def submit(
        self,
        user: str,
        program: str,
        scenario: str,
        options: str,
        *,
        scenario_toml: str | None = None,
        admin: bool = False,
        share: FairShare | None = None,
        job_id: str | None = None,
        table: str | None = None,
    ) -> Job:
        """A new job, queued at its user's turn; an admin's goes before every other user's.
        With ``share``, a user other than an admin past its limits is refused
        (:class:`QueueRefused`). ``job_id``: one of :func:`new_job_id`, for a job whose files
        are in place before it is queued; ``table``: the table it asked for (None: any)."""
        job_id = job_id or new_job_id()
        now = self.clock()
        with self._db() as db:
            if share is not None and not admin:
                _within_share(db, user, share, now)
            seq = db.execute("SELECT COALESCE(MAX(seq), 0) + 1 FROM jobs").fetchone()[0]
            last = db.execute(
                "SELECT MAX(tag) FROM jobs WHERE user = ? AND state = 'queued'", (user,)
            ).fetchone()[0]
            taken = db.execute("SELECT tag FROM clock").fetchone()[0]
            tag = max(last or 0, taken) + 1
            db.execute(
                "INSERT INTO jobs (id, user, program, scenario, options, state, submitted_s, state_s,"
                " seq, scenario_toml, priority, tag, table_name)"
                " VALUES (?, ?, ?, ?, ?, 'queued', ?, ?, ?, ?, ?, ?, ?)",
                (
                    job_id,
                    user,
                    program,
                    scenario,
                    options,
                    now,
                    now,
                    seq,
                    scenario_toml,
                    int(admin),
                    tag,
                    table,
                ),
            )
        return self.get(job_id)

    def claim(
        self, table: str | None = None, *, worker: str | None = None, lease_s: float | None = None
    ) -> Job | None:
        """The next queued job (:data:`_ORDER`) that ``table`` serves (one that asked for no
        table, or for this one), now checking (and its attempt counted); None if none waits.
        A ``worker``'s claim is a lease of ``lease_s``: its secret is the job's
        :attr:`Job.lease`, and it lapses unless renewed (:meth:`heartbeat`)."""
        now = self.clock()
        lease = None if worker is None else secrets.token_hex(16)
        until = None if lease_s is None else now + lease_s
        with self._db() as db:
            row = db.execute(
                "SELECT id, tag FROM jobs WHERE state = 'queued' AND (table_name IS NULL OR table_name = ?)"
                f" ORDER BY {_ORDER} LIMIT 1",
                (table,),
            ).fetchone()
            if row is None:
                return None
            db.execute(
                "UPDATE jobs SET state = 'checking', state_s = ?, started_s = ?, attempts = attempts + 1,"
                " reason = '', worker = ?, lease = ?, lease_until_s = ? WHERE id = ?",
                (now, now, worker, lease, until, row["id"]),
            )
            db.execute("UPDATE clock SET tag = MAX(tag, ?)", (row["tag"],))
        return self.get(row["id"])

    def adopt(self, job: Job) -> Job:
        """A job leased from a lab server, into a worker's own queue as it was leased
        (checking, its attempts counted there), for the job's code to record its phases in as
        it does on a server."""
        fields = asdict(job)
        names = ", ".join(fields)
        with self._db() as db:
            db.execute(
                f"INSERT OR REPLACE INTO jobs ({names}) VALUES ({', '.join('?' for _ in fields)})",
                tuple(fields.values()),
            )
        return self.get(job.id)

    def move(self, job_id: str, state: str, reason: str = "") -> Job:
        """The job into ``state`` with ``reason``; a final state records when it ended. A job
        already final stays as it is (a cancel that raced the job's end)."""
        if state not in STATES:
            raise ValueError(f"no job state {state!r}: one of {', '.join(STATES)}")
        now = self.clock()
        final = ", ".join(f"'{s}'" for s in FINAL)
        with self._db() as db:
            db.execute(
                "UPDATE jobs SET state = ?, reason = ?, state_s = ?,"
                " ended_s = CASE WHEN ? THEN ? ELSE ended_s END,"
                " lease = CASE WHEN ? THEN NULL ELSE lease END"
                f" WHERE id = ? AND state NOT IN ({final})",
                (state, reason, now, state in FINAL, now, state == "queued", job_id),
            )
        return self.get(job_id)

    def lab_failed(self, job_id: str, why: str) -> Job:
        """The lab could not run the job (not the program's doing): queued again at its
        place the first time, ``error`` saying ``why`` after :data:`MAX_ATTEMPTS`."""
        job = self.get(job_id)
        if job.attempts >= MAX_ATTEMPTS:
            return self.move(job_id, "error", f"{why}, {job.attempts} times: the lab could not run it")
        return self.move(job_id, "queued", f"{why}; queued again")

    def say(self, job_id: str, reason: str) -> Job:
        """A new reason for an active job, its state and the time it entered it kept."""
        with self._db() as db:
            db.execute(
                "UPDATE jobs SET reason = ? WHERE id = ? AND state IN ('checking', 'running')",
                (reason, job_id),
            )
        return self.get(job_id)

    def cancel(self, job_id: str, by: str) -> Job:
        """A queued job is cancelled at once; an active one is asked to stop (its runner ends
        it, stopping the robots, and records it cancelled)."""
        job = self.get(job_id)
        if job.state == "queued":
            return self.move(job_id, "cancelled", f"cancelled by {by} while queued")
        if job.state in ACTIVE:
            self.ask_stop(job_id, f"cancelled by {by}")
        return self.get(job_id)

    def ask_stop(self, job_id: str, reason: str) -> None:
        """An active job asked to stop and end cancelled, ``reason`` saying by whom."""
        with self._db() as db:
            db.execute(
                "UPDATE jobs SET cancel_asked = 1, reason = ?"
                " WHERE id = ? AND state IN ('checking', 'running')",
                (reason, job_id),
            )

    def recover(self, lease_s: float = 0.0) -> list[Job]:
        """On a server's start: every job its own runner left checking or running when it died
        is queued again at its place, or ends in ``error`` as interrupted when it already was
        once. A worker's job goes on: its lease is renewed for ``lease_s`` from now (the
        worker could not reach a dead server; a worker that is gone lets it lapse)."""
        with self._db() as db:
            rows = db.execute(
                "SELECT id FROM jobs WHERE state IN ('checking', 'running') AND lease IS NULL"
            ).fetchall()
            db.execute(
                "UPDATE jobs SET lease_until_s = ?"
                " WHERE state IN ('checking', 'running') AND lease IS NOT NULL",
                (self.clock() + lease_s,),
            )
        return [
            self.lab_failed(row["id"], "interrupted: the lab server stopped while it ran") for row in rows
        ]

    # ------------------------------------------------------------ leases
    def heartbeat(self, job_id: str, lease: str, state: str, reason: str, lease_s: float) -> Job | None:
        """A worker's word on its job: the lease renewed for ``lease_s``, the job's phase
        (checking or running) and reason as the worker has them (a reason a cancel set is
        kept). None when the lease is not the job's (it lapsed, the job was queued again or
        ended): the worker must stop the job, and its word counts for nothing."""
        if state not in ACTIVE:
            raise ValueError(f"a heartbeat's state is {' or '.join(ACTIVE)}, not {state!r}")
        now = self.clock()
        with self._db() as db:
            renewed = db.execute(
                "UPDATE jobs SET lease_until_s = ?,"
                " state_s = CASE WHEN state != ? THEN ? ELSE state_s END, state = ?,"
                " reason = CASE WHEN cancel_asked THEN reason ELSE ? END"
                " WHERE id = ? AND lease = ? AND state IN ('checking', 'running') AND lease_until_s >= ?",
                (now + lease_s, state, now, state, reason, job_id, lease, now),
            ).rowcount
        return self.get(job_id) if renewed else None

    def record(
        self,
        job_id: str,
        lease: str,
        state: str,
        reason: str,
        *,
        archive: Path | None = None,
        to: Path | None = None,
    ) -> bool:
        """A worker's end of its job, recorded once: with the job's lease, while the job is
        active and the lease has not lapsed, the job moves to ``state`` (a final one, or
        queued again: the worker's own queue has counted its attempts) and ``archive`` (its
        results, as uploaded) becomes ``to``, in one transaction. The same word again (a
        worker that did not hear the answer) is taken as said once: True, nothing changes.
        False for anything else: a lapsed or another's lease, a job that ended otherwise."""
        if state not in (*FINAL, "queued"):
            raise ValueError(f"a job's end is one of {', '.join(FINAL)} or queued, not {state!r}")
        now = self.clock()
        with self._db() as db:
            recorded = db.execute(
                "UPDATE jobs SET state = ?, reason = ?, state_s = ?,"
                " ended_s = CASE WHEN ? THEN ? ELSE ended_s END,"
                " lease = CASE WHEN ? THEN NULL ELSE lease END"
                " WHERE id = ? AND lease = ? AND state IN ('checking', 'running') AND lease_until_s >= ?",
                (state, reason, now, state in FINAL, now, state == "queued", job_id, lease, now),
            ).rowcount
            if recorded and archive is not None and to is not None:
                os.replace(archive, to)  # within the transaction: a failed move records nothing
            if not recorded:
                again = db.execute(
                    "SELECT 1 FROM jobs WHERE id = ? AND lease = ? AND state = ? AND reason = ?",
                    (job_id, lease, state, reason),
                ).fetchone()
                return again is not None
        return True

    def expire_leases(self) -> list[Job]:
        """Jobs whose worker has not been heard from within its lease: lost mid-job, each is
        queued again once, then ends in ``error`` as interrupted (as a job is when its
        server dies under it); one its user cancelled ends cancelled. One statement, so a
        heartbeat that comes as the lease lapses either renews it or finds it gone."""
        now = self.clock()
        lost = "'interrupted: its worker ' || worker || ' was lost mid-job (its lease lapsed)'"
        twice = "', ' || attempts || ' times: the lab could not run it'"
        with self._db() as db:
            rows = db.execute(
                "UPDATE jobs SET lease = NULL, state_s = :now,"
                " state = CASE WHEN cancel_asked THEN 'cancelled'"
                "  WHEN attempts >= :most THEN 'error' ELSE 'queued' END,"
                " reason = CASE WHEN cancel_asked THEN reason || ' (its worker was lost)'"
                f"  WHEN attempts >= :most THEN {lost} || {twice}"
                f"  ELSE {lost} || '; queued again' END,"
                " ended_s = CASE WHEN cancel_asked OR attempts >= :most THEN :now ELSE ended_s END"
                " WHERE state IN ('checking', 'running') AND lease IS NOT NULL AND lease_until_s < :now"
                " RETURNING id",
                {"now": now, "most": MAX_ATTEMPTS},
            ).fetchall()
        return [self.get(row["id"]) for row in rows]

    # --------------------------------------------------------------- reads
    def get(self, job_id: str) -> Job:
        with self._db() as db:
            row = db.execute("SELECT * FROM jobs WHERE id = ?", (job_id,)).fetchone()
        if row is None:
            raise KeyError(job_id)
        return Job(**dict(row))

    def jobs(self, user: str | None = None) -> list[Job]:
        """Every job (of ``user``, if given), oldest first."""
        with self._db() as db:
            if user is None:
                rows = db.execute("SELECT * FROM jobs ORDER BY seq").fetchall()
            else:
                rows = db.execute("SELECT * FROM jobs WHERE user = ? ORDER BY seq", (user,)).fetchall()
        return [Job(**dict(row)) for row in rows]

    def line(self) -> tuple[list[Job], list[Job]]:
        """The jobs checking or running, and the queued ones in the order they will be taken."""
        with self._db() as db:
            active = db.execute("SELECT * FROM jobs WHERE state IN ('checking', 'running')").fetchall()
            queued = db.execute(f"SELECT * FROM jobs WHERE state = 'queued' ORDER BY {_ORDER}").fetchall()
        return [Job(**dict(r)) for r in active], [Job(**dict(r)) for r in queued]


def _within_share(db: sqlite3.Connection, user: str, share: FairShare, now: float) -> None:
    waiting = db.execute("SELECT COUNT(*) FROM jobs WHERE user = ? AND state = 'queued'", (user,)).fetchone()[
        0
    ]
    if waiting >= share.max_queued:
        raise QueueRefused(
            f"{user} has {waiting} jobs queued, the most a user may have waiting: "
            "submit again once one has started"
        )
    recent = db.execute(
        "SELECT COUNT(*), MIN(submitted_s) FROM jobs WHERE user = ? AND submitted_s > ?", (user, now - 60.0)
    ).fetchone()
    if recent[0] >= share.per_minute:
        wait_s = max(1, int(recent[1] + 60.0 - now + 1))
        raise QueueRefused(
            f"{user} has submitted {recent[0]} jobs in the last minute, the most a user may: "
            f"submit again in {wait_s} s"
        )
