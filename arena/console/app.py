"""The console's ASGI application: the page, its assets, a WebSocket per browser, plots, results.

Every browser gets the loop's events in order, and of the state messages and
camera frames only the newest (a slow browser skips frames; it never holds
up the loop or another browser). A browser that leaves more than
:data:`~arena.console.limits.OUTBOX_LIMIT` events unread is told so in the
close frame and disconnected: no event is dropped unsaid. What a browser
sends is validated (:mod:`arena.console.messages`), held to a budget
(:class:`~arena.console.limits.CommandBudget`; stops are never limited) and
queued for the loop's thread; the reply says what happened or why it was
refused. A frame that is not a command (binary, too long, not UTF-8) closes
the socket with the WebSocket close code that says why, and one log line.
When a browser goes away, the robots it was driving by hand are stopped.

With a token, every HTTP route and the WebSocket need it (``?token=`` or the
cookie the page sets); anything else gets 401, or the WebSocket is closed.
Served on a local address, the console answers only to local host names, so a
page of another site whose name is made to point at 127.0.0.1 (DNS rebinding)
gets 421.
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
from typing import TYPE_CHECKING, Any
from urllib.parse import parse_qs

from starlette.applications import Starlette
from starlette.requests import Request
from starlette.responses import FileResponse, JSONResponse, PlainTextResponse, Response
from starlette.routing import Mount, Route, WebSocketRoute
from starlette.staticfiles import StaticFiles
from starlette.types import ASGIApp, Receive, Scope, Send
from starlette.websockets import WebSocket, WebSocketDisconnect

from arena.console.command_table import is_urgent, parse
from arena.console.lab_panel import lab_routes
from arena.console.limits import OUTBOX_LIMIT, CommandBudget
from arena.console.messages import MAX_MESSAGE_BYTES, BadMessage, StopRobot
from arena.console.options import ConsoleOptions
from arena.console.outbound import Reply
from arena.console.session import ConsoleSession
from stack.runtime.fleet import CommandRefused

if TYPE_CHECKING:
    from lab.client import LabClient

log = logging.getLogger(__name__)

STATIC = Path(__file__).parent / "static"
TOKEN_COOKIE = "arena_token"


LOCAL_NAMES = ("localhost", "127.0.0.1", "::1")
"""The host names a console served on a local address answers to."""


class Client:
    """One browser's outbox: every event, and the newest state and frame."""

    def __init__(self) -> None:
        self.events: deque[dict[str, Any]] = deque()
        self.state: dict[str, Any] | None = None
        self.frame: bytes | None = None
        self.wake = asyncio.Event()
        self.too_slow = asyncio.Event()
        """Set once :data:`OUTBOX_LIMIT` events are waiting: the browser is disconnected."""
        self.budget = CommandBudget()

    def offer(self, message: dict[str, Any] | bytes) -> None:
        if isinstance(message, bytes):
            self.frame = message
        elif message.get("type") == "state":
            self.state = message
        elif len(self.events) >= OUTBOX_LIMIT:
            self.too_slow.set()
            return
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
    test) and is let through, under the token where there is one. Over HTTP, a request a page
    of another site or port made (its Sec-Fetch-Site says so) is refused too, but for a link
    followed to the console."""

    def __init__(
        self,
        app: ASGIApp,
        token: str | None,
        session: ConsoleSession,
        hub: Hub,
        allowed_origins: tuple[str, ...] = (),
        allowed_hosts: tuple[str, ...] | None = None,
    ) -> None:
        self.app, self.token = app, token
        self.session, self.hub = session, hub
        self.allowed_origins = frozenset(o.rstrip("/").lower() for o in allowed_origins)
        """Other origins whose pages may drive the robots (a lab's dashboard)."""
        self.allowed_hosts = None if allowed_hosts is None else frozenset(h.lower() for h in allowed_hosts)
        """The host names it answers to (None: any, as on a public address, under a token)."""

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] in ("http", "websocket") and not self._known_host(scope):
            host = _header(scope, b"host")
            log.warning("console: refused a request for host %r", host)
            if scope["type"] == "websocket":
                await send({"type": "websocket.close", "code": 1008, "reason": "unknown host"})
                return
            await PlainTextResponse(
                f"421: this console answers to {', '.join(sorted(self.allowed_hosts or ()))}, not {host!r}",
                status_code=421,
            )(scope, receive, send)
            return
        if scope["type"] == "http" and not self._from_this_site(scope):
            log.warning("console: refused %s from another site's page", scope.get("path"))
            await PlainTextResponse("403: another site's page may not use this console", status_code=403)(
                scope, receive, send
            )
            return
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

    def _known_host(self, scope: Scope) -> bool:
        if self.allowed_hosts is None:
            return True
        host = (_header(scope, b"host") or "").lower()
        name = (
            host[1:].split("]")[0]
            if host.startswith("[")
            else host.rsplit(":", 1)[0]
            if ":" in host
            else host
        )
        return name in self.allowed_hosts

    def _from_this_site(self, scope: Scope) -> bool:
        """An HTTP request that a page of another origin made (a script's fetch, an image, a
        form), with the token's cookie riding along: browsers say so in Sec-Fetch-Site, and it
        is refused. Following a link to the console (a navigation) is let through, as is any
        client that is no browser (no such header)."""
        site = _header(scope, b"sec-fetch-site")
        if site in (None, "same-origin", "none") or _header(scope, b"sec-fetch-mode") == "navigate":
            return True
        origin = (_header(scope, b"origin") or "").rstrip("/").lower()
        return origin in self.allowed_origins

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
    options: ConsoleOptions,
    *,
    token: str | None = None,
    allowed_origins: tuple[str, ...] = (),
    allowed_hosts: tuple[str, ...] | None = None,
    lab: LabClient | None = None,
) -> ConsoleApp:
    """The console for ``options``; its mission starts with the server and stops with it.
    ``allowed_hosts``: the host names it answers to (:data:`LOCAL_NAMES` for a local bind);
    ``lab``: the lab server its Lab panel shows (:mod:`arena.console.lab_panel`)."""
    hub = Hub()
    session = ConsoleSession(options, hub.publish, lab=lab is not None)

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
            {"ready": session.ready.is_set(), "error": session.error, "watchers": session.feed.watchers}
        )

    async def socket(websocket: WebSocket) -> None:
        await websocket.accept()
        client = Client()
        hub.clients.add(client)
        session.feed.watchers += 1
        driving: set[int] = set()
        replies: set[asyncio.Task] = set()
        pump = asyncio.create_task(client.pump(websocket))
        reader = asyncio.create_task(_read(websocket, client, session, driving, replies))
        watchdog = asyncio.create_task(client.too_slow.wait())
        try:
            client.offer(await asyncio.wrap_future(session.hello()))
            await asyncio.wait((reader, watchdog), return_when=asyncio.FIRST_COMPLETED)
            if client.too_slow.is_set():
                log.warning("console: a browser left %d events unread: disconnected", OUTBOX_LIMIT)
                pump.cancel()
                with contextlib.suppress(Exception):
                    await asyncio.wait_for(
                        websocket.close(1008, f"too slow: {OUTBOX_LIMIT} messages unread; reload the page"),
                        5.0,
                    )
        finally:
            for task in (pump, reader, watchdog):
                task.cancel()
            hub.clients.discard(client)
            session.feed.watchers -= 1
            for robot in driving:  # a browser gone never leaves a robot driving
                session.submit(StopRobot(type="stop", robot=robot))

    app = Starlette(
        routes=[
            Route("/", index),
            Route("/health", health),
            Route("/plots/{robot}.png", plot),
            Route("/download", download),
            WebSocketRoute("/ws", socket),
            *lab_routes(lab),
            Mount("/static", StaticFiles(directory=STATIC), name="static"),
        ],
        lifespan=lifespan,
    )
    return ConsoleApp(app, token, session, hub, allowed_origins, allowed_hosts)


async def _read(
    websocket: WebSocket,
    client: Client,
    session: ConsoleSession,
    driving: set[int],
    replies: set[asyncio.Task],
) -> None:
    """The browser's commands, until it goes away or sends a frame that is not one."""
    while True:
        # A queued frame is received without a pause: yield, or a flooding browser would keep
        # every other browser's messages waiting (850 ms between two states under 5 floods).
        await asyncio.sleep(0)
        try:
            received = await websocket.receive()
        except WebSocketDisconnect:
            return
        if received["type"] == "websocket.disconnect":
            if received.get("code") == 1007:
                log.warning("console: closed a WebSocket (1007): a text frame that was not UTF-8")
            return
        if received.get("bytes") is not None:
            await _refuse_frame(websocket, 1003, "binary frames are not commands")
            return
        text: str = received.get("text") or ""
        if len(text) > MAX_MESSAGE_BYTES:
            await _refuse_frame(
                websocket, 1009, f"a message of {len(text)} characters; at most {MAX_MESSAGE_BYTES}"
            )
            return
        try:
            message = parse(text)
        except BadMessage as exc:
            client.offer(Reply(id=exc.message_id, ok=False, reason=f"bad message: {exc}").json_dict())
            continue
        if not is_urgent(message.type) and not client.budget.take():
            client.offer(
                Reply(
                    id=message.id, command=message.type, ok=False, reason=client.budget.refusal()
                ).json_dict()
            )
            continue
        if message.type == "drive":
            driving.add(message.robot)
        task = asyncio.create_task(_reply(client, message, session))
        replies.add(task)
        task.add_done_callback(replies.discard)


async def _refuse_frame(websocket: WebSocket, code: int, reason: str) -> None:
    log.warning("console: closed a WebSocket (%d): %s", code, reason)
    with contextlib.suppress(Exception):
        await websocket.close(code, reason)


async def _reply(client: Client, message: Any, session: ConsoleSession) -> None:
    reply = Reply(id=message.id, command=message.type, ok=True)
    try:
        reply.result = await asyncio.wrap_future(session.submit(message))
    except CommandRefused as exc:
        reply.ok, reply.reason = False, str(exc)
    except Exception as exc:  # a bug must not kill the browser's connection; it is logged and said
        log.exception("console command %s failed", message.type)
        reply.ok, reply.reason = False, f"error: {exc}"
    client.offer(reply.json_dict())
