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
from pathlib import Path

from lab.job import job_folder
from lab.queue import ACTIVE, Job, JobQueue
from lab.server_settings import ServerSettings

log = logging.getLogger(__name__)

GRACE_S = 10.0
"""How long a job's process has, once told to stop, to stop its robots and leave [s]."""


class JobRunner:
    def __init__(self, state: Path, queue: JobQueue, settings: ServerSettings, poll_s: float = 0.1) -> None:
        self.state = state
        self.queue = queue
        self.settings = settings
        self.poll_s = poll_s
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
            job = self.queue.claim()
            if job is None:
                self._stopping.wait(self.poll_s)
                continue
            self.current = job
            try:
                self._run(job)
            except Exception:  # the runner itself must go on to the next job
                log.exception("job %s", job.id)
                self.queue.lab_failed(job.id, "the lab server failed running it (see its log)")
            finally:
                self.current = None

    def _run(self, job: Job) -> None:
        folder = job_folder(self.state, job.id)
        with open(folder / "job.log", "ab") as out:
            process = subprocess.Popen(
                [sys.executable, "-m", "lab.job", str(self.state), job.id, str(os.getpid())],
                stdin=subprocess.DEVNULL,
                stdout=out,
                stderr=subprocess.STDOUT,
                start_new_session=True,
            )
        deadline = time.monotonic() + self.settings.job_limit_s
        why = ""
        while process.poll() is None:
            if not why:
                if self._stopping.is_set():
                    why = "stopping"
                elif time.monotonic() > deadline:
                    why = "time limit"
                elif self.queue.get(job.id).cancel_asked:
                    why = "cancel"
                if why:
                    _end(process)
            time.sleep(self.poll_s)
        ended = self.queue.get(job.id)
        if ended.state not in ACTIVE:
            return
        if why == "time limit":
            self.queue.move(
                job.id, "failed", f"over its time limit of {self.settings.job_limit_s:g} s: stopped"
            )
        elif why == "cancel" or ended.cancel_asked:
            self.queue.move(job.id, "cancelled", ended.reason or "cancelled")
        elif why == "stopping":
            self.queue.move(job.id, "queued", "the lab server stopped while it ran; queued again")
        else:
            self.queue.lab_failed(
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
