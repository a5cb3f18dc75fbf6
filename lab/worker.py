"""``arena lab worker``: one table (or twin host) behind a lab server's queue.

The worker leases the next job its table serves (:mod:`lab.worker_api`), runs it through
the job code a server runs (:func:`lab.runner.run_in_process`: the check, the run on this
worker's backend, the sandbox, the time limit), and sends its results and its end. The
job's phases are recorded in a queue of the worker's own (its ``--state``), with the
server's attempt count, so each decision (failed, error, queued again) is the one a
server would take; a heartbeat carries them to the server and renews the lease, and brings
back a cancel; the job's live view goes to the server as it changes (:mod:`lab.live_relay`).

A worker that loses its lease (killed, cut off past the lease, a server that queued the
job again) is heard no more: its heartbeat is refused, it stops the job (its robots) and
drops what it had; the job runs elsewhere, once more, or ends as interrupted.
"""

from __future__ import annotations

import base64
import logging
import shutil
import threading
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from lab.client import LabClient, LabClientError
from lab.job import job_folder, live_folder
from lab.jobs import Job
from lab.live_relay import LiveRelay
from lab.queue import ACTIVE, FINAL, JobQueue
from lab.results import pack
from lab.runner import run_in_process
from lab.server_settings import ServerSettings

log = logging.getLogger(__name__)

HEARTBEAT_S = 2.0
"""The longest between two heartbeats [s] (a third of the lease when that is shorter)."""


@dataclass(frozen=True)
class WorkerSpec:
    server: str
    name: str
    """The worker's own name (the server lists it, and each job says which worker ran it)."""
    table: str
    """The table it serves: it takes the jobs that asked for it, and those that asked for none."""
    backend: ServerSettings
    """This table's backend, its devices and its profile (the safety filter and the job
    limit are the server's)."""
    state: Path
    token: str | None = None
    poll_s: float = 1.0
    """How long it waits before asking again when no job waits [s]."""


class Worker:
    def __init__(self, spec: WorkerSpec, client: LabClient | None = None) -> None:
        self.spec = spec
        self.client = client or LabClient(spec.server, spec.token)
        self.stopping = threading.Event()

    def serve(self) -> None:
        """Jobs, one after another, until :attr:`stopping` is set."""
        while not self.stopping.is_set():
            try:
                took = self.take_one()
            except LabClientError as exc:
                log.warning("lab worker %s: %s", self.spec.name, exc)
                took = False
            if not took:
                self.stopping.wait(self.spec.poll_s)

    def take_one(self) -> bool:
        """The next job this table serves, run and reported; False when none waits."""
        answer = self.client.post(
            "/api/worker/lease",
            {"worker": self.spec.name, "table": self.spec.table, "backend": self.spec.backend.backend},
        )
        if answer["job"] is None:
            return False
        leased: dict[str, Any] = {**answer["job"], "lease": None, "lease_until_s": None}
        job = Job(**leased)
        lease, lab = str(answer["lease"]), answer["settings"]
        work = self.spec.state / "current"
        shutil.rmtree(work, ignore_errors=True)  # what a worker killed mid-job left
        queue = JobQueue(work / "lab.sqlite")
        settings = replace(self.spec.backend, safety=lab["safety"], job_limit_s=lab["job_limit_s"])
        settings.save(work)
        folder = job_folder(work, job.id)
        folder.mkdir(parents=True)
        for name, content in answer["files"].items():
            if name in ("program.py", "program.onnx", "program.toml"):
                (folder / name).write_bytes(base64.b64decode(content))
        queue.adopt(job)
        print(f"job {job.id}: leased ({job.user}'s {job.program} on {job.scenario})", flush=True)
        beat = Heartbeat(self.client, job.id, lease, queue, min(HEARTBEAT_S, float(lab["lease_s"]) / 3))
        beat.start()
        live = LiveRelay(self.client, job.id, lease, live_folder(folder))
        live.start()
        reported = False
        try:
            run_in_process(
                work,
                queue,
                job,
                limit_s=settings.job_limit_s,
                poll_s=0.1,
                stop=lambda: (
                    beat.lost or ("the lab worker stopped while it ran" if self.stopping.is_set() else "")
                ),
            )
            live.stop()  # its last view before its end (the server takes none after)
            if not beat.lost:
                reported = self._report(queue.get(job.id), lease, folder, work / "results.tar.gz", beat)
        finally:
            live.stop()  # (stopped already, unless the run raised)
            beat.stop()
        if not reported:
            print(f"job {job.id}: dropped: {beat.lost or 'its end was not sent'}", flush=True)
        return True

    def _report(self, ended: Job, lease: str, folder: Path, archive: Path, beat: Heartbeat) -> bool:
        """The job's results (a final end's) and its end, sent until the server takes them
        (True) or says the lease is gone (the heartbeat keeps the lease meanwhile)."""
        path = f"/api/worker/jobs/{ended.id}"
        if ended.state in FINAL:
            pack(folder, archive)
        while not beat.lost:
            try:
                if ended.state in FINAL:
                    self.client.post_file(f"{path}/archive?lease={lease}", archive, "application/gzip")
                self.client.post(
                    f"{path}/end", {"lease": lease, "state": ended.state, "reason": ended.reason}
                )
                print(f"job {ended.id}: {ended.state}: {ended.reason}", flush=True)
                return True
            except LabClientError as exc:
                if exc.status == 409:
                    beat.lost = str(exc)
                    return False
                log.warning("job %s: its end not sent yet: %s", ended.id, exc)
                time.sleep(beat.period_s)
        return False


class Heartbeat:
    """The job's phase and reason to the server every ``period_s``, its lease renewed; a
    cancel the server heard of into the worker's queue; :attr:`lost` says why once the
    server refuses the lease."""

    def __init__(self, client: LabClient, job_id: str, lease: str, queue: JobQueue, period_s: float) -> None:
        self.client, self.job_id, self.lease, self.queue = client, job_id, lease, queue
        self.period_s = period_s
        self.lost = ""
        self._said: tuple[str, str] = ("checking", "")
        self._stopping = threading.Event()
        self._thread = threading.Thread(target=self._loop, name=f"lab-heartbeat-{job_id}", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stopping.set()
        self._thread.join()

    def _loop(self) -> None:
        while not self._stopping.wait(self.period_s) and not self.lost:
            self.beat()

    def beat(self) -> dict[str, Any] | None:
        job = self.queue.get(self.job_id)
        if job.state in ACTIVE:  # once it has ended here, the last phase holds until the end is sent
            self._said = (job.state, job.reason)
        try:
            answer = self.client.post(
                f"/api/worker/jobs/{self.job_id}/heartbeat",
                {"lease": self.lease, "state": self._said[0], "reason": self._said[1]},
            )
        except LabClientError as exc:
            if exc.status == 409:
                self.lost = f"the server no longer holds its lease ({exc})"
            else:
                log.warning("job %s: heartbeat not heard: %s", self.job_id, exc)
            return None
        if answer.get("cancel") and not job.cancel_asked:
            self.queue.ask_stop(self.job_id, str(answer.get("reason") or "cancelled"))
        return answer
