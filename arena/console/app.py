"""The console's ASGI application: the page, its assets, a WebSocket per browser, plots, results.

Every browser gets the loop's events in order, and of the state messages and
camera frames only the newest (a slow browser skips frames; it never holds
up the loop or another browser). What a browser sends is validated
(:mod:`arena.console.messages`) and queued for the loop's thread; the reply
says what happened or why it was refused. When a browser goes away, the
robots it was driving by hand are stopped.

With a token, every HTTP route and the WebSocket need it (``?token=`` or the
cookie the page sets); anything else gets 401, or the WebSocket is closed.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
import secrets
from collections import deque
from collections.abc import AsyncIterator
from http.cookies import SimpleCookie
from pathlib import Path
from typing import Any
from urllib.parse import parse_qs

from starlette.applications import Starlette
from starlette.requests import Request
from starlette.responses import FileResponse, JSONResponse, PlainTextResponse, Response
from starlette.routing import Mount, Route, WebSocketRoute
from starlette.staticfiles import StaticFiles
from starlette.types import ASGIApp, Receive, Scope, Send
from starlette.websockets import WebSocket, WebSocketDisconnect

from arena.console.messages import BadMessage, RobotCommand, parse
from arena.console.session import ConsoleOptions, ConsoleSession
from stack.runtime.fleet import CommandRefused

log = logging.getLogger(__name__)

STATIC = Path(__file__).parent / "static"
TOKEN_COOKIE = "arena_token"


class Client:
    """One browser's outbox: every event, and the newest state and frame."""

    def __init__(self) -> None:
        self.events: deque[dict[str, Any]] = deque(maxlen=500)
        self.state: dict[str, Any] | None = None
        self.frame: bytes | None = None
        self.wake = asyncio.Event()

    def offer(self, message: dict[str, Any] | bytes) -> None:
        if isinstance(message, bytes):
            self.frame = message
        elif message.get("type") == "state":
            self.state = message
        else:
            self.events.append(message)
        self.wake.set()

    async def pump(self, websocket: WebSocket) -> None:
        while True:
            await self.wake.wait()
            self.wake.clear()
            while self.events:
                await websocket.send_text(json.dumps(self.events.popleft()))
            state, self.state = self.state, None
            if state is not None:
                await websocket.send_text(json.dumps(state))
            frame, self.frame = self.frame, None
            if frame is not None:
                await websocket.send_bytes(frame)


class Hub:
    """The connected browsers; the loop's threads publish through :meth:`publish`."""

    def __init__(self) -> None:
        self.clients: set[Client] = set()
        self.loop: asyncio.AbstractEventLoop | None = None

    def publish(self, message: dict[str, Any] | bytes) -> None:
        loop = self.loop
        if loop is not None and not loop.is_closed():
            with contextlib.suppress(RuntimeError):  # the server is shutting down
                loop.call_soon_threadsafe(self._fan_out, message)

    def _fan_out(self, message: dict[str, Any] | bytes) -> None:
        for client in self.clients:
            client.offer(message)


class ConsoleApp:
    """The console as an ASGI application; with a token set, nothing is served without it.

    The WebSocket drives the robots, so it takes only the console's own page: a browser sends
    the page's origin with every WebSocket it opens, and one from another origin (any other
    site, or another port of this host) is refused, token or not (a cookie rides along to
    any port of the host). A client that sends no origin is not a browser page (a script, a
    test) and is let through, under the token where there is one."""

    def __init__(
        self,
        app: ASGIApp,
        token: str | None,
        session: ConsoleSession,
        hub: Hub,
        allowed_origins: tuple[str, ...] = (),
    ) -> None:
        self.app, self.token = app, token
        self.session, self.hub = session, hub
        self.allowed_origins = frozenset(o.rstrip("/").lower() for o in allowed_origins)
        """Other origins whose pages may drive the robots (a lab's dashboard)."""

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] == "websocket" and not self._same_origin(scope):
            log.warning("console: refused a WebSocket from %s", _header(scope, b"origin"))
            await send({"type": "websocket.close", "code": 1008, "reason": "another origin's page"})
            return
        if self.token is None or scope["type"] not in ("http", "websocket") or self._allowed(scope):
            await self.app(scope, receive, send)
            return
        if scope["type"] == "websocket":
            await send({"type": "websocket.close", "code": 1008, "reason": "a valid token is needed"})
            return
        await PlainTextResponse("401: a valid token is needed (?token=...)", status_code=401)(
            scope, receive, send
        )

    def _same_origin(self, scope: Scope) -> bool:
        origin = _header(scope, b"origin")
        if origin is None:
            return True
        origin = origin.rstrip("/").lower()
        host = (_header(scope, b"host") or "").lower()
        scheme = "https" if scope.get("scheme") in ("wss", "https") else "http"
        return origin == f"{scheme}://{host}" or origin in self.allowed_origins

    def _allowed(self, scope: Scope) -> bool:
        assert self.token is not None
        query = parse_qs(scope.get("query_string", b"").decode("latin-1"))
        given = query.get("token", [""])[0]
        if not given:
            for name, value in scope.get("headers", []):
                if name == b"cookie":
                    cookie = SimpleCookie(value.decode("latin-1"))
                    if TOKEN_COOKIE in cookie:
                        given = cookie[TOKEN_COOKIE].value
        return secrets.compare_digest(given.encode(), self.token.encode())


def _header(scope: Scope, name: bytes) -> str | None:
    for key, value in scope.get("headers", []):
        if key == name:
            return value.decode("latin-1")
    return None


def create_app(
    options: ConsoleOptions, *, token: str | None = None, allowed_origins: tuple[str, ...] = ()
) -> ConsoleApp:
    """The console for ``options``; its mission starts with the server and stops with it."""
    hub = Hub()
    session = ConsoleSession(options, hub.publish)

    @contextlib.asynccontextmanager
    async def lifespan(app: Starlette) -> AsyncIterator[None]:
        hub.loop = asyncio.get_running_loop()
        session.start()
        try:
            yield
        finally:
            await asyncio.to_thread(session.close)

    async def index(request: Request) -> Response:
        response = FileResponse(STATIC / "index.html")
        if token is not None:
            response.set_cookie(TOKEN_COOKIE, token, httponly=True, samesite="strict")
        return response

    async def plot(request: Request) -> Response:
        try:
            robot = int(request.path_params["robot"])
        except ValueError:
            return PlainTextResponse("no such robot", status_code=404)
        path = session.plot_path(robot)
        if path is None:
            return PlainTextResponse(f"no plot of robot {robot} yet: it has not finished", status_code=404)
        return FileResponse(path, media_type="image/png", headers={"Cache-Control": "no-store"})

    async def download(request: Request) -> Response:
        try:
            data = await asyncio.wrap_future(session.download())
        except CommandRefused as exc:
            return PlainTextResponse(str(exc), status_code=409)
        name = session.out.name if session.out is not None else "run"
        return Response(
            data,
            media_type="application/zip",
            headers={"Content-Disposition": f'attachment; filename="{name}.zip"'},
        )

    async def health(request: Request) -> Response:
        return JSONResponse(
            {"ready": session.ready.is_set(), "error": session.error, "watchers": session.watchers}
        )

    async def socket(websocket: WebSocket) -> None:
        await websocket.accept()
        client = Client()
        hub.clients.add(client)
        session.watchers += 1
        driving: set[int] = set()
        replies: set[asyncio.Task] = set()
        pump = asyncio.create_task(client.pump(websocket))
        try:
            client.offer(await asyncio.wrap_future(session.hello()))
            while True:
                received = await websocket.receive()
                if received["type"] == "websocket.disconnect":
                    break
                text: str | bytes = received.get("text") or received.get("bytes") or b""
                try:
                    message = parse(text)
                except BadMessage as exc:
                    reason = f"bad message: {exc}"
                    client.offer({"type": "reply", "id": exc.message_id, "ok": False, "reason": reason})
                    continue
                if message.type == "drive":
                    driving.add(message.robot)
                task = asyncio.create_task(_reply(client, message, session))
                replies.add(task)
                task.add_done_callback(replies.discard)
        except WebSocketDisconnect:
            pass
        finally:
            pump.cancel()
            hub.clients.discard(client)
            session.watchers -= 1
            for robot in driving:  # a browser gone never leaves a robot driving
                session.submit(RobotCommand(type="stop", robot=robot))

    app = Starlette(
        routes=[
            Route("/", index),
            Route("/health", health),
            Route("/plots/{robot}.png", plot),
            Route("/download", download),
            WebSocketRoute("/ws", socket),
            Mount("/static", StaticFiles(directory=STATIC), name="static"),
        ],
        lifespan=lifespan,
    )
    return ConsoleApp(app, token, session, hub, allowed_origins)


async def _reply(client: Client, message: Any, session: ConsoleSession) -> None:
    try:
        result = await asyncio.wrap_future(session.submit(message))
        client.offer(
            {"type": "reply", "id": message.id, "command": message.type, "ok": True, "result": result}
        )
    except CommandRefused as exc:
        client.offer(
            {"type": "reply", "id": message.id, "command": message.type, "ok": False, "reason": str(exc)}
        )
    except Exception as exc:  # a bug must not kill the browser's connection; it is logged and said
        log.exception("console command %s failed", message.type)
        client.offer(
            {
                "type": "reply",
                "id": message.id,
                "command": message.type,
                "ok": False,
                "reason": f"error: {exc}",
            }
        )
