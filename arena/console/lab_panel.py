"""The console's Lab panel, server side: the lab server's queue, a running job's live view,
cancel and results, under the console's own guard (its token, its host and site checks).

The console asks the lab server itself (:class:`lab.client.LabClient`, with the console's
lab token), so the page never holds that token and never calls another origin. Routes:

    GET  /lab/jobs                 {"jobs": [...]} (the lab token's user's, or everyone's for an admin)
    POST /lab/jobs/{id}/cancel     the job, cancelled
    GET  /lab/jobs/{id}/live       the running job's robots, from its live view
    GET  /lab/jobs/{id}/live.jpg   its newest camera frame, drawn over
    GET  /lab/jobs/{id}/results    the ended job's folder, as job-ID.tar.gz

A refusal of the lab server keeps its status and message (``{"error": ...}``); a lab server
that does not answer is 502, saying so. Without ``--lab`` these routes say 404; the page,
told by the hello that there is no lab, hides the panel and never asks them.
"""

from __future__ import annotations

import asyncio
import re
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from starlette.responses import JSONResponse, Response
from starlette.routing import Route

if TYPE_CHECKING:
    from starlette.requests import Request

    from lab.client import LabClient

JOB_ID = re.compile(r"^[A-Za-z0-9_-]{1,64}$")


def lab_routes(client: LabClient | None) -> list[Route]:
    async def ask(
        request: Request, call: Callable[[LabClient, str], Any], respond: Callable[[Any], Response]
    ) -> Response:
        from lab.client import LabClientError

        if client is None:
            return JSONResponse(
                {"error": "this console has no lab (arena console --lab URL)"}, status_code=404
            )
        job_id = request.path_params.get("job_id", "")
        if job_id and not JOB_ID.match(job_id):
            return JSONResponse({"error": f"no job {job_id!r}"}, status_code=404)
        try:
            answer = await asyncio.to_thread(call, client, job_id)
        except LabClientError as exc:
            message = str(exc).split(": ", 2)[-1] if exc.status is not None else str(exc)
            return JSONResponse({"error": message}, status_code=exc.status or 502)
        return respond(answer)

    def route(
        path: str,
        call: Callable[[LabClient, str], Any],
        respond: Callable[[Any], Response],
        method: str = "GET",
    ) -> Route:
        async def endpoint(request: Request) -> Response:
            return await ask(request, call, respond)

        return Route(path, endpoint, methods=[method])

    def jpeg(data: bytes) -> Response:
        return Response(data, media_type="image/jpeg", headers={"Cache-Control": "no-store"})

    def tarball(job_id: str) -> Callable[[bytes], Response]:
        return lambda data: Response(
            data,
            media_type="application/gzip",
            headers={"Content-Disposition": f'attachment; filename="job-{job_id}.tar.gz"'},
        )

    async def results(request: Request) -> Response:
        return await ask(request, lambda c, job_id: c.archive(job_id), tarball(request.path_params["job_id"]))

    return [
        route("/lab/jobs", lambda c, _: {"jobs": c.jobs()}, JSONResponse),
        route("/lab/jobs/{job_id}/cancel", lambda c, job_id: c.cancel(job_id), JSONResponse, "POST"),
        route("/lab/jobs/{job_id}/live", lambda c, job_id: c.live(job_id), JSONResponse),
        route("/lab/jobs/{job_id}/live.jpg", lambda c, job_id: c.live_frame(job_id), jpeg),
        Route("/lab/jobs/{job_id}/results", results, methods=["GET"]),
    ]
