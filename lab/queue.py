"""The lab's queue of jobs, durable: one SQLite file in the server's state folder, every change
of a job's state one committed transaction. A server killed at any moment loses no job; on
its restart a job that was checking or running is queued again (once), or failed as
"interrupted" when it had already been interrupted before.

States: queued -> checking -> running -> done | failed; cancelled from any but the last
two. Each job keeps when it entered its state and why (the reason a person reads).
"""

from __future__ import annotations

import sqlite3
import time
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from lab.results import keep_private

STATES = ("queued", "checking", "running", "done", "failed", "cancelled")
ACTIVE = ("checking", "running")
FINAL = ("done", "failed", "cancelled")
MAX_ATTEMPTS = 2
"""A job interrupted this many times (the server killed under it) fails as interrupted."""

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
"""


@dataclass(frozen=True)
class Job:
    id: str
    user: str
    program: str
    """The program's file name as submitted."""
    scenario: str
    options: str
    """The job's options as JSON (episodes, duration, faults...)."""
    state: str
    reason: str
    submitted_s: float
    state_s: float
    """When it entered its state (Unix time) [s]."""
    started_s: float | None
    ended_s: float | None
    attempts: int
    cancel_asked: bool
    seq: int

    def as_json(self, position: int | None = None) -> dict[str, Any]:
        data = asdict(self)
        data["cancel_asked"] = bool(self.cancel_asked)
        data["position"] = position
        return data


class JobQueue:
    def __init__(self, path: Path) -> None:
        self.path = path
        keep_private(path)
        with self._db() as db:
            db.execute("PRAGMA journal_mode=WAL")  # kept in the file: once is enough
            db.executescript(_SCHEMA)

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
    def submit(self, user: str, program: str, scenario: str, options: str) -> Job:
        job_id = uuid.uuid4().hex[:12]
        now = time.time()
        with self._db() as db:
            seq = db.execute("SELECT COALESCE(MAX(seq), 0) + 1 FROM jobs").fetchone()[0]
            db.execute(
                "INSERT INTO jobs (id, user, program, scenario, options, state, submitted_s, state_s, seq)"
                " VALUES (?, ?, ?, ?, ?, 'queued', ?, ?, ?)",
                (job_id, user, program, scenario, options, now, now, seq),
            )
        return self.get(job_id)

    def claim(self) -> Job | None:
        """The oldest queued job, now checking (and its attempt counted); None if none waits."""
        now = time.time()
        with self._db() as db:
            row = db.execute("SELECT id FROM jobs WHERE state = 'queued' ORDER BY seq LIMIT 1").fetchone()
            if row is None:
                return None
            db.execute(
                "UPDATE jobs SET state = 'checking', state_s = ?, started_s = ?, attempts = attempts + 1,"
                " reason = '' WHERE id = ?",
                (now, now, row["id"]),
            )
        return self.get(row["id"])

    def move(self, job_id: str, state: str, reason: str = "") -> Job:
        """The job into ``state`` with ``reason``; a final state records when it ended. A job
        already final stays as it is (a cancel that raced the job's end)."""
        if state not in STATES:
            raise ValueError(f"no job state {state!r}: one of {', '.join(STATES)}")
        now = time.time()
        with self._db() as db:
            db.execute(
                "UPDATE jobs SET state = ?, reason = ?, state_s = ?,"
                " ended_s = CASE WHEN ? THEN ? ELSE ended_s END"
                " WHERE id = ? AND state NOT IN ('done', 'failed', 'cancelled')",
                (state, reason, now, state in FINAL, now, job_id),
            )
        return self.get(job_id)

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
            with self._db() as db:
                db.execute(
                    "UPDATE jobs SET cancel_asked = 1, reason = ? WHERE id = ?",
                    (f"cancelled by {by}", job_id),
                )
        return self.get(job_id)

    def recover(self) -> list[Job]:
        """On a server's start: every job left checking or running by one that died is queued
        again at its place, or failed as interrupted when it already was once."""
        with self._db() as db:
            rows = db.execute(
                "SELECT id, attempts FROM jobs WHERE state IN ('checking', 'running')"
            ).fetchall()
        recovered = []
        for row in rows:
            if row["attempts"] >= MAX_ATTEMPTS:
                why = f"interrupted: the lab server stopped while it ran, {row['attempts']} times"
                recovered.append(self.move(row["id"], "failed", why))
            else:
                recovered.append(
                    self.move(row["id"], "queued", "interrupted: the lab server stopped; queued again")
                )
        return recovered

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

    def position(self, job: Job) -> int | None:
        """How many jobs are ahead of a queued one (0: it is next); None once it has left the
        queue."""
        if job.state != "queued":
            return None
        with self._db() as db:
            ahead = db.execute(
                "SELECT COUNT(*) FROM jobs"
                " WHERE (state = 'queued' AND seq < ?) OR state IN ('checking', 'running')",
                (job.seq,),
            ).fetchone()[0]
        return int(ahead)

    def positions(self) -> dict[str, int]:
        """Every queued job's :meth:`position`, in one read (a listing of many)."""
        with self._db() as db:
            active = db.execute(
                "SELECT COUNT(*) FROM jobs WHERE state IN ('checking', 'running')"
            ).fetchone()[0]
            queued = db.execute("SELECT id FROM jobs WHERE state = 'queued' ORDER BY seq").fetchall()
        return {row["id"]: int(active) + k for k, row in enumerate(queued)}
