"""The lab server's side of its workers (``arena lab worker``, :mod:`lab.worker`): jobs
leased to them over HTTP, their heartbeats, their results taken once.

    POST /api/worker/lease               {"worker", "table", "backend"} -> {"job": null} or
                                         {"job", "lease", "lease_s", "files", "settings"}
    POST /api/worker/jobs/{id}/heartbeat {"lease", "state", "reason"} -> {"cancel", "reason"}
    POST /api/worker/jobs/{id}/archive?lease=L   the job's results, application/gzip
    POST /api/worker/jobs/{id}/live      {"lease", "state", "frame"} -> {"frame"}: the job's live
                                         view (run.live_view's state, its JPEG in base64)
    POST /api/worker/jobs/{id}/end       {"lease", "state", "reason"} -> {"recorded": true}
    GET  /api/workers                    the workers heard from lately, and their jobs

A lease lasts ``lease_s`` from the worker's last word; one that lapses (the worker killed,
cut off) puts its job back in the queue once, then ends it in ``error`` as interrupted
(:meth:`lab.queue.JobQueue.expire_leases`, which :class:`LeaseWatch` calls). Only the
lease's holder, while it holds it, is heard: a worker back with a lapsed lease gets 409
for its heartbeat and its results, and its job's record is another worker's. The end is
recorded once (:meth:`lab.queue.JobQueue.record`): the same end sent again changes
nothing, and is answered as taken.

Workers need a token whose user is a worker (``worker = true`` in the users file); a
server without one takes its local user's.
"""

from __future__ import annotations

import base64
import hashlib
import json
import threading
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from lab.job import job_folder, live_folder, table_name
from lab.jobs import Job
from lab.queue import ACTIVE, JobQueue
from lab.results import ARCHIVES
from lab.sizes import MAX_RESULTS_BYTES, too_big

if TYPE_CHECKING:
    from collections.abc import Callable

    from starlette.requests import Request
    from starlette.responses import Response
    from starlette.routing import Route

PROGRAM_FILES = ("program.py", "program.onnx", "program.toml")
"""A job's files that go to its worker."""
SEEN_S = 300.0
"""How long a worker is listed once last heard from [s]."""


@dataclass
class WorkerSeen:
    name: str
    table: str
    backend: str
    seen_s: float
    job: str | None = None


class WorkerRoll:
    """The workers heard from, by name (the server's memory: a restarted server knows them
    again at their next word), for the listing and the queue's forecast."""

    def __init__(self, clock: Callable[[], float] = time.time) -> None:
        self.clock = clock
        self._seen: dict[str, WorkerSeen] = {}

    def asked(self, name: str, table: str, backend: str, job: str | None) -> None:
        """A worker asked for work (and was given ``job``, or none)."""
        self._seen[name] = WorkerSeen(name, table, backend, self.clock(), job)

    def heard(self, name: str | None) -> None:
        if name in self._seen:
            self._seen[name].seen_s = self.clock()

    def ended(self, job_id: str) -> None:
        for worker in self._seen.values():
            if worker.job == job_id:
                worker.job = None

    def recent(self) -> list[WorkerSeen]:
        """The workers heard from in the last :data:`SEEN_S`, by name."""
        now = self.clock()
        return [w for _, w in sorted(self._seen.items()) if now - w.seen_s < SEEN_S]


@dataclass(frozen=True)
class WorkerSettings:
    """What a worker runs its jobs with that is the lab's, not the table's."""

    safety: str = "barriers"
    job_limit_s: float = 1800.0
    lease_s: float = 30.0


class LeaseWatch:
    """Lapses leases as they pass (every quarter of a lease), in a thread of the server's."""

    def __init__(self, queue: JobQueue, lease_s: float) -> None:
        self.queue = queue
        self.period_s = max(0.05, lease_s / 4)
        self._stopping = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="lab-leases", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stopping.set()
        self._thread.join()

    def _loop(self) -> None:
        while not self._stopping.wait(self.period_s):
            self.queue.expire_leases()


def worker_routes(
    state: Path,
    queue: JobQueue,
    caller: Callable[[Request], Any],
    settings: WorkerSettings,
    error: Callable[[int, str], Exception],
    body: Callable[[Request], Any],
    roll: WorkerRoll,
) -> list[Route]:
    """The routes above; ``caller`` the request's user (refusing those without a token),
    ``error`` the server's error with a status, ``body`` its reader of a JSON body, ``roll``
    where the workers heard from are kept."""
    from starlette.responses import JSONResponse
    from starlette.routing import Route

    archives = state / ARCHIVES

    def as_worker(request: Request) -> Any:
        user = caller(request)
        if not user.worker:
            raise error(403, f"{user.name} is not a worker (worker = true in the server's users file)")
        return user

    def leased(request: Request, lease: Any) -> Job:
        try:
            job = queue.get(request.path_params["job_id"])
        except KeyError:
            raise error(404, f"no job {request.path_params['job_id']}") from None
        if not isinstance(lease, str) or job.lease != lease or job.state not in ACTIVE:
            raise error(409, f"job {job.id}: not under this lease (it lapsed, or the job has moved on)")
        return job

    async def lease(request: Request) -> Response:
        as_worker(request)
        given = await body(request)
        try:
            name = table_name(given.get("worker"), "worker")
            table = table_name(given.get("table"), "table")
        except ValueError as exc:
            raise error(400, str(exc)) from None
        backend = str(given.get("backend", ""))[:40]
        queue.expire_leases()
        job = queue.claim(table, worker=name, lease_s=settings.lease_s)
        roll.asked(name, table, backend, None if job is None else job.id)
        if job is None:
            return JSONResponse({"job": None})
        folder = job_folder(state, job.id)
        files = {
            name: base64.b64encode((folder / name).read_bytes()).decode()
            for name in PROGRAM_FILES
            if (folder / name).is_file()
        }
        record = asdict(job)
        record.pop("lease")
        return JSONResponse({"job": record, "lease": job.lease, "files": files, "settings": asdict(settings)})

    async def heartbeat(request: Request) -> Response:
        as_worker(request)
        given = await body(request)
        job = leased(request, given.get("lease"))
        state_now, reason = given.get("state"), given.get("reason")
        if state_now not in ACTIVE or not isinstance(reason, str):
            raise error(400, f"a heartbeat says the job's state ({' or '.join(ACTIVE)}) and its reason")
        renewed = queue.heartbeat(job.id, str(job.lease), state_now, reason[:2000], settings.lease_s)
        if renewed is None:
            raise error(409, f"job {job.id}: not under this lease (it lapsed, or the job has moved on)")
        roll.heard(job.worker)
        return JSONResponse({"cancel": bool(renewed.cancel_asked), "reason": renewed.reason})

    def partial(job_id: str, lease: str) -> Path:
        return archives / f"{job_id}.{hashlib.sha256(lease.encode()).hexdigest()[:16]}.partial"

    async def archive(request: Request) -> Response:
        as_worker(request)
        job = leased(request, request.query_params.get("lease"))
        declared = request.headers.get("content-length", "")
        if declared.isdigit() and int(declared) > MAX_RESULTS_BYTES:
            raise error(413, too_big("a job's results", int(declared), MAX_RESULTS_BYTES))
        archives.mkdir(mode=0o700, exist_ok=True)
        path = partial(job.id, str(job.lease))
        size = 0
        with open(path, "wb") as out:
            async for chunk in request.stream():
                size += len(chunk)
                if size > MAX_RESULTS_BYTES:
                    out.close()
                    path.unlink(missing_ok=True)
                    raise error(413, too_big("a job's results", size, MAX_RESULTS_BYTES))
                out.write(chunk)
        return JSONResponse({"received_bytes": size})

    async def live(request: Request) -> Response:
        """The running job's live view from its worker, served as a server's own job's is."""
        from run.live_view import LIVE_FRAME, LIVE_STATE, write_whole

        as_worker(request)
        given = await body(request)
        job = leased(request, given.get("lease"))
        view, frame = given.get("state"), given.get("frame")
        if not isinstance(view, dict) or not (frame is None or isinstance(frame, str)):
            raise error(400, "a live view says the job's state (an object) and its frame (base64 or null)")
        try:
            jpeg = None if frame is None else base64.b64decode(frame, validate=True)
        except ValueError:
            raise error(400, "a live view's frame is not base64") from None
        if jpeg is not None and not jpeg.startswith(b"\xff\xd8\xff"):
            raise error(400, "a live view's frame is not a JPEG")
        folder = live_folder(job_folder(state, job.id))
        folder.mkdir(mode=0o700, parents=True, exist_ok=True)
        if jpeg is not None:
            write_whole(folder / LIVE_FRAME, jpeg)
        write_whole(folder / LIVE_STATE, json.dumps(view).encode())
        return JSONResponse({"frame": view.get("frame")})

    async def end(request: Request) -> Response:
        as_worker(request)
        given = await body(request)
        lease_given, state_end, reason = given.get("lease"), given.get("state"), given.get("reason")
        if not (isinstance(lease_given, str) and isinstance(state_end, str) and isinstance(reason, str)):
            raise error(400, "an end says the job's lease, its state and its reason")
        job_id = request.path_params["job_id"]
        try:
            active = queue.get(job_id).state in ACTIVE
        except KeyError:
            raise error(404, f"no job {job_id}") from None
        path = partial(job_id, lease_given)
        final = state_end != "queued"
        if final and active and not path.is_file():
            raise error(400, f"job {job_id}: its results come before its end (POST .../archive)")
        try:
            recorded = queue.record(
                job_id,
                lease_given,
                state_end,
                reason[:2000],
                archive=path if final and path.is_file() else None,
                to=archives / f"{job_id}.tar.gz",
            )
        except ValueError as exc:
            raise error(400, str(exc)) from None
        path.unlink(missing_ok=True)
        if not recorded:
            raise error(409, f"job {job_id}: not under this lease (it lapsed, or the job has moved on)")
        roll.ended(job_id)
        return JSONResponse({"recorded": True})

    async def workers(request: Request) -> Response:
        caller(request)
        return JSONResponse({"workers": [asdict(w) for w in roll.recent()]})

    return [
        Route("/api/worker/lease", lease, methods=["POST"]),
        Route("/api/worker/jobs/{job_id}/heartbeat", heartbeat, methods=["POST"]),
        Route("/api/worker/jobs/{job_id}/archive", archive, methods=["POST"]),
        Route("/api/worker/jobs/{job_id}/live", live, methods=["POST"]),
        Route("/api/worker/jobs/{job_id}/end", end, methods=["POST"]),
        Route("/api/workers", workers, methods=["GET"]),
    ]
