"""The lab server's runner: one job at a time, each in its own process (:mod:`lab.job`), ended
with SIGTERM (its robots stopped) when it is cancelled, passes its time limit or the server
stops, and killed if it does not end soon after. A job the lab itself failed (its process
ended without a verdict) is queued again once, then ends in ``error``."""

from __future__ import annotations

import logging
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path

from lab.job import job_folder
from lab.jobs import Job
from lab.queue import ACTIVE, JobQueue
from lab.server_settings import ServerSettings

log = logging.getLogger(__name__)

GRACE_S = 10.0
"""How long a job's process has, once told to stop, to stop its robots and leave [s]."""


class JobRunner:
    """The server's own runner: the jobs of its ``table`` (and those that asked for none),
    one at a time."""

    def __init__(
        self,
        state: Path,
        queue: JobQueue,
        settings: ServerSettings,
        poll_s: float = 0.1,
        table: str | None = None,
    ) -> None:
        self.state = state
        self.queue = queue
        self.settings = settings
        self.poll_s = poll_s
        self.table = table
        self.current: Job | None = None
        self._stopping = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="lab-runner", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        """Stop taking jobs; a job running is stopped and queued again (the next server runs it)."""
        self._stopping.set()
        self._thread.join()

    def _loop(self) -> None:
        while not self._stopping.is_set():
            job = self.queue.claim(self.table)
            if job is None:
                self._stopping.wait(self.poll_s)
                continue
            self.current = job
            try:
                run_in_process(
                    self.state,
                    self.queue,
                    job,
                    limit_s=self.settings.job_limit_s,
                    poll_s=self.poll_s,
                    stop=lambda: "the lab server stopped while it ran" if self._stopping.is_set() else "",
                )
            except Exception:  # the runner itself must go on to the next job
                log.exception("job %s", job.id)
                self.queue.lab_failed(job.id, "the lab server failed running it (see its log)")
            finally:
                self.current = None


def run_in_process(
    state: Path,
    queue: JobQueue,
    job: Job,
    *,
    limit_s: float,
    poll_s: float,
    stop: Callable[[], str],
) -> None:
    """``job`` of ``state``'s ``queue`` in a process of its own (:mod:`lab.job`), which dies
    with this one, until it ends; its end recorded in ``queue``: by the job's process (its
    verdict), or here when it was ended over its limit ``limit_s`` (failed), on a cancel
    (cancelled), because ``stop()`` gave a reason (queued again, saying it) or when it left
    without a verdict (the lab's fault: :meth:`JobQueue.lab_failed`)."""
    folder = job_folder(state, job.id)
    with open(folder / "job.log", "ab") as out:
        process = subprocess.Popen(
            [sys.executable, "-m", "lab.job", str(state), job.id, str(os.getpid())],
            stdin=subprocess.DEVNULL,
            stdout=out,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
    deadline = time.monotonic() + limit_s
    why = stopped = ""
    while process.poll() is None:
        if not why:
            stopped = stop()
            if stopped:
                why = "stopping"
            elif time.monotonic() > deadline:
                why = "time limit"
            elif queue.get(job.id).cancel_asked:
                why = "cancel"
            if why:
                _end(process)
        try:
            process.wait(timeout=poll_s)  # back at once when it ends
        except subprocess.TimeoutExpired:
            pass
    ended = queue.get(job.id)
    if ended.state not in ACTIVE:
        return
    if why == "time limit":
        queue.move(job.id, "failed", f"over its time limit of {limit_s:g} s: stopped")
    elif why == "cancel" or ended.cancel_asked:
        queue.move(job.id, "cancelled", ended.reason or "cancelled")
    elif why == "stopping":
        queue.move(job.id, "queued", f"{stopped}; queued again")
    else:
        queue.lab_failed(
            job.id, f"the job's process ended without a verdict (exit code {process.returncode})"
        )


def _end(process: subprocess.Popen[bytes]) -> None:
    """SIGTERM (the job stops its robots and its program), then SIGKILL after the grace."""
    try:
        os.killpg(process.pid, signal.SIGTERM)
        process.wait(timeout=GRACE_S)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)
        process.wait()
    except ProcessLookupError:
        pass
