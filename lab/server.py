"""``arena lab serve``: the lab's HTTP API over its queue (Starlette, as the console is).

    POST /api/jobs                 {"program_name", "program", "scenario" | "scenario_toml",
                                   "options"} -> {"id", ...} (a policy: "program" the model in
                                   base64, and "manifest")
    GET  /api/jobs                 the caller's jobs (an admin's: everyone's), with positions
    GET  /api/jobs/{id}            {"id", "state", "position", "eta_s", "reason", ...}
    POST /api/jobs/{id}/cancel     the owner or an admin
    GET  /api/jobs/{id}/results    a .tar.gz of the job's folder, once it has ended
    GET  /api/jobs/{id}/live       the running job's robots: {"t_s", "robots", "frame", ...}
    GET  /api/jobs/{id}/live.jpg   its newest camera frame, drawn over (run.live_view)
    /api/worker/..., /api/workers  the workers' side: leases, heartbeats, results (lab.worker_api)

Who is asking: a bearer token from the users file (``[users.NAME] token = "..."``, ``admin =
true`` for those who may see and cancel any job, whose jobs go first and who are held to no
share). Without a users file the server answers only on a loopback address, to one local
user who is admin, and only to its own host names and origin (:mod:`lab.site_guard`); any
other address needs one. A scenario is a shipped one's name or the job's own TOML text,
never a path (:mod:`lab.scenarios`); sizes are :mod:`lab.sizes`'s. Errors are JSON
``{"error": "..."}`` with a status that says what kind (429: past the user's fair share).
"""

from __future__ import annotations

import base64
import json
import secrets
import shutil
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from lab.forecast import Table, forecast
from lab.job import JobOptions, job_folder, live_folder
from lab.jobs import Forecast, Job
from lab.queue import FINAL, FairShare, JobQueue, QueueRefused, new_job_id
from lab.results import ResultsArchives
from lab.scenarios import ScenarioTooBig, from_submission
from lab.sizes import MAX_BODY_BYTES, MAX_MANIFEST_BYTES, MAX_PROGRAM_BYTES, too_big
from lab.worker_api import WorkerRoll, WorkerSettings, worker_routes
from run.live_view import LIVE_FRAME, LIVE_STATE

if TYPE_CHECKING:
    from starlette.requests import Request
    from starlette.responses import Response

    from lab.site_guard import SiteGuard


@dataclass(frozen=True)
class User:
    name: str
    admin: bool = False
    worker: bool = False
    """May lease jobs and record their ends (``arena lab worker``'s token)."""


class Users:
    """Who may submit, by token; None: the one local user (a loopback server without a file)."""

    def __init__(self, by_token: dict[str, User] | None) -> None:
        self.by_token = by_token

    @classmethod
    def load(cls, path: Path | None) -> Users:
        if path is None:
            return cls(None)
        data = tomllib.loads(path.read_text())
        users = data.get("users")
        if not isinstance(users, dict) or not users:
            raise ValueError(f"{path}: no [users.NAME] tables")
        by_token: dict[str, User] = {}
        for name, entry in users.items():
            token = entry.get("token") if isinstance(entry, dict) else None
            if not isinstance(token, str) or len(token) < 16:
                raise ValueError(f"{path}: users.{name}: a token of at least 16 characters is needed")
            if token in by_token:
                raise ValueError(f"{path}: users.{name}: the same token as users.{by_token[token].name}")
            by_token[token] = User(name, bool(entry.get("admin", False)), bool(entry.get("worker", False)))
        return cls(by_token)

    def who(self, authorization: str | None) -> User | None:
        if self.by_token is None:
            return User("local", admin=True, worker=True)
        scheme, _, given = (authorization or "").strip().partition(" ")
        if scheme.lower() != "bearer" or not given.strip():  # a scheme's name is case-insensitive
            return None
        given = given.strip()
        for token, user in self.by_token.items():
            if secrets.compare_digest(token, given):
                return user
        return None


class LabError(Exception):
    def __init__(self, status: int, message: str) -> None:
        super().__init__(message)
        self.status = status


def create_app(
    state: Path,
    queue: JobQueue,
    users: Users,
    *,
    profile: str | None = None,
    job_limit_s: float = 1800.0,
    share: FairShare | None = None,
    workers: WorkerSettings | None = None,
    table: str | None = None,
) -> SiteGuard:
    """The API over ``queue``; ``profile`` is the server's (an uploaded scenario is checked
    under it), ``job_limit_s`` its job limit (the estimates are held to it), ``share`` each
    user's fair share (:class:`FairShare`'s defaults when not given), ``workers`` what its
    workers' leases and jobs are held to (:mod:`lab.worker_api`; its defaults when not
    given), ``table`` the table its own runner serves (None: it runs no job itself, its
    workers do)."""
    from starlette.applications import Starlette
    from starlette.responses import JSONResponse
    from starlette.routing import Route

    from lab.site_guard import LOCAL_NAMES, SiteGuard

    archives = ResultsArchives(state)
    share = share or FairShare()
    roll = WorkerRoll()

    def forecasts() -> dict[str, Forecast]:
        """Each queued job's place and start on the tables taking from the queue now."""
        takers = [Table(table)] if table is not None else []
        takers += [Table(w.table, w.name) for w in roll.recent()]
        return forecast(*queue.line(), takers, job_limit_s, queue.clock())

    def caller(request: Request) -> User:
        user = users.who(request.headers.get("authorization"))
        if user is None:
            raise LabError(401, "a valid token is needed (Authorization: Bearer TOKEN)")
        return user

    def own_job(request: Request, user: User) -> Job:
        try:
            job = queue.get(request.path_params["job_id"])
        except KeyError:
            raise LabError(404, f"no job {request.path_params['job_id']}") from None
        if job.user != user.name and not user.admin:
            raise LabError(404, f"no job {job.id}")  # another's job is not even said to exist
        return job

    def as_json(job: Job) -> dict[str, Any]:
        return job.as_json(forecasts().get(job.id))

    async def submit(request: Request) -> Response:
        user = caller(request)
        body = await _body(request)
        name = body.get("program_name")
        files = _program_files(name, body)  # name is a file's name from here on
        try:
            scenario = from_submission(body.get("scenario"), body.get("scenario_toml"))
            options = JobOptions.from_json(_options(body.get("options")))
            scenario.config(profile=profile, faults=options.faults)
        except ScenarioTooBig as exc:
            raise LabError(413, str(exc)) from None
        except (ValueError, TypeError) as exc:
            raise LabError(400, str(exc)) from None
        job_id = new_job_id()
        folder = job_folder(state, job_id)
        folder.mkdir(parents=True)  # the files in place before the runner may take the job
        for file_name, content in files.items():
            (folder / file_name).write_bytes(content)
        try:
            job = queue.submit(
                user.name,
                str(name),
                scenario.name,
                json.dumps(_options(body.get("options"))),
                scenario_toml=scenario.toml,
                admin=user.admin,
                share=share,
                job_id=job_id,
                table=options.table,
            )
        except QueueRefused as exc:
            shutil.rmtree(folder, ignore_errors=True)
            raise LabError(429, str(exc)) from None
        return JSONResponse({"id": job.id, **as_json(job)}, status_code=201)

    async def listing(request: Request) -> Response:
        user = caller(request)
        jobs = queue.jobs(None if user.admin else user.name)
        ahead = forecasts()
        return JSONResponse({"jobs": [job.as_json(ahead.get(job.id)) for job in jobs]})

    async def status(request: Request) -> Response:
        return JSONResponse(as_json(own_job(request, caller(request))))

    async def cancel(request: Request) -> Response:
        user = caller(request)
        job = own_job(request, user)
        if job.state in FINAL:
            raise LabError(409, f"job {job.id} has ended already ({job.state})")
        return JSONResponse(as_json(queue.cancel(job.id, user.name)))

    async def results(request: Request) -> Response:
        from starlette.responses import FileResponse

        job = own_job(request, caller(request))
        if job.state not in FINAL:
            raise LabError(409, f"job {job.id} is {job.state}: its results come once it has ended")
        return FileResponse(
            await archives.archive(job.id, job_folder(state, job.id)), media_type="application/gzip"
        )

    def live_file(request: Request, name: str) -> Path:
        job = own_job(request, caller(request))
        path = live_folder(job_folder(state, job.id)) / name
        if not path.is_file():
            raise LabError(
                404, f"job {job.id} has no live view (it is {job.state}; the view comes once it runs)"
            )
        return path

    async def live(request: Request) -> Response:
        from starlette.responses import Response

        return Response(live_file(request, LIVE_STATE).read_bytes(), media_type="application/json")

    async def live_frame(request: Request) -> Response:
        from starlette.responses import Response

        data = live_file(request, LIVE_FRAME).read_bytes()
        return Response(data, media_type="image/jpeg", headers={"Cache-Control": "no-store"})

    routes = [
        Route("/api/jobs", submit, methods=["POST"]),
        Route("/api/jobs", listing, methods=["GET"]),
        Route("/api/jobs/{job_id}", status, methods=["GET"]),
        Route("/api/jobs/{job_id}/cancel", cancel, methods=["POST"]),
        Route("/api/jobs/{job_id}/results", results, methods=["GET"]),
        Route("/api/jobs/{job_id}/live", live, methods=["GET"]),
        Route("/api/jobs/{job_id}/live.jpg", live_frame, methods=["GET"]),
        *worker_routes(
            state,
            queue,
            caller,
            workers or WorkerSettings(job_limit_s=job_limit_s),
            LabError,
            _body,
            roll,
        ),
    ]

    async def lab_error(request: Request, exc: Exception) -> Response:
        assert isinstance(exc, LabError)
        return JSONResponse({"error": str(exc)}, status_code=exc.status)

    app = Starlette(routes=routes, exception_handlers={LabError: lab_error})
    return SiteGuard(app, LOCAL_NAMES if users.by_token is None else None)


def _options(given: Any) -> dict[str, Any]:
    if given is None:
        return {}
    if not isinstance(given, dict):
        raise LabError(400, "options: an object of the job's options (episodes, duration_s, faults)")
    return given


def _program_files(name: Any, body: dict[str, Any]) -> dict[str, bytes]:
    """The job's program files from a submission: ``program.py``, or a policy's
    ``program.onnx`` and ``program.toml`` (its manifest, checked here)."""
    if (
        not isinstance(name, str)
        or "/" in name
        or name.startswith(".")
        or not name.endswith((".py", ".onnx"))
    ):
        raise LabError(
            400, f"program_name {name!r}: a Python file's name (my_program.py) or a policy's (policy.onnx)"
        )
    program = body.get("program")
    if not isinstance(program, str):
        raise LabError(400, "program: the program's source as text, or a policy's model in base64")
    if name.endswith(".py"):
        source = program.encode("utf-8", errors="replace")
        if len(source) > MAX_PROGRAM_BYTES:
            raise LabError(413, too_big(name, len(source), MAX_PROGRAM_BYTES))
        return {"program.py": source}
    from lab.policy import PolicyError, PolicyManifest

    manifest = body.get("manifest")
    if not isinstance(manifest, str):
        raise LabError(400, "manifest: a policy's manifest (the TOML beside its model), as text")
    if len(manifest.encode("utf-8", errors="replace")) > MAX_MANIFEST_BYTES:
        raise LabError(
            413, too_big("the manifest", len(manifest.encode("utf-8", errors="replace")), MAX_MANIFEST_BYTES)
        )
    try:
        PolicyManifest.parse(manifest, "manifest")
        model = base64.b64decode(program, validate=True)
    except PolicyError as exc:
        raise LabError(400, str(exc)) from None
    except ValueError:
        raise LabError(400, "program: a policy's model must come in base64") from None
    if len(model) > MAX_PROGRAM_BYTES:
        raise LabError(413, too_big(name, len(model), MAX_PROGRAM_BYTES))
    return {"program.onnx": model, "program.toml": manifest.encode()}


async def _body(request: Request) -> dict[str, Any]:
    """The submission's JSON object: refused unread past :data:`MAX_BODY_BYTES` by its
    Content-Length, and as it comes past that."""
    declared = request.headers.get("content-length", "")
    if declared.isdigit() and int(declared) > MAX_BODY_BYTES:
        raise LabError(413, too_big("the submission", int(declared), MAX_BODY_BYTES))
    raw = bytearray()
    async for chunk in request.stream():
        raw += chunk
        if len(raw) > MAX_BODY_BYTES:
            raise LabError(
                413, f"the submission is over {MAX_BODY_BYTES:,} bytes, the most a lab server takes"
            )
    try:
        body = json.loads(raw)
    except (ValueError, RecursionError):
        raise LabError(400, "the body is not JSON (or nested too deeply)") from None
    if not isinstance(body, dict):
        raise LabError(400, "the body is not a JSON object")
    return body
