"""The lab server's guard against browsers' pages of other sites (the console's rules,
:mod:`arena.console.app`): a server without a users file answers to its user with no token
at all, so any page the user opens could otherwise submit and cancel jobs as them.

- **Host**: a server on this machine's own address answers only to its names
  (``localhost``, ``127.0.0.1``, ``::1``); a page of another site whose name is made to point
  here (DNS rebinding) gets 421.
- **Sec-Fetch-Site** and **Origin**: a request a browser made for a page of another origin
  (another site, or another port of this host) says so, and gets 403, whatever its kind
  (a navigation too: a form's POST is one).
- **JSON only**: a POST's body is ``application/json`` (415 otherwise), or a worker's
  results, ``application/gzip``. A page of another site can send ``text/plain`` or a form
  without asking, but either of these only after a CORS preflight, which this server never
  grants.

A client that is not a browser (``arena lab``, the console's Lab panel, a script) sends
neither Origin nor Sec-Fetch-Site and passes. The last two rules hold with a users file too
(a bearer token cannot ride along with another site's request, but nothing is lost).
"""

from __future__ import annotations

import json
import logging

from starlette.types import ASGIApp, Receive, Scope, Send

log = logging.getLogger(__name__)

LOCAL_NAMES = ("localhost", "127.0.0.1", "::1")
"""The host names a server on this machine's own address answers to."""
BODY_KINDS = ("application/json", "application/gzip")
"""What a POST may carry: neither is a kind a page of another site may send unasked."""


class SiteGuard:
    def __init__(self, app: ASGIApp, allowed_hosts: tuple[str, ...] | None) -> None:
        self.app = app
        self.allowed_hosts = None if allowed_hosts is None else frozenset(h.lower() for h in allowed_hosts)
        """The host names it answers to (None: any, as a server with a users file)."""

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        refused = self.refusal(scope)
        if refused is None:
            await self.app(scope, receive, send)
            return
        status, message = refused
        log.warning("lab server: refused %s %s: %s", scope.get("method"), scope.get("path"), message)
        body = json.dumps({"error": message}).encode()
        headers = [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode())]
        await send({"type": "http.response.start", "status": status, "headers": headers})
        await send({"type": "http.response.body", "body": body})

    def refusal(self, scope: Scope) -> tuple[int, str] | None:
        """Why the request is refused (its status and message), None if it is not."""
        host = (_header(scope, b"host") or "").lower()
        if self.allowed_hosts is not None and _host_name(host) not in self.allowed_hosts:
            names = ", ".join(sorted(self.allowed_hosts))
            return 421, f"this lab server answers to {names}, not {host!r}"
        site = _header(scope, b"sec-fetch-site")
        origin = _header(scope, b"origin")
        scheme = "https" if scope.get("scheme") == "https" else "http"
        if site not in (None, "same-origin", "none") or (
            origin is not None and origin.rstrip("/").lower() != f"{scheme}://{host}"
        ):
            return 403, "another site's page may not use this lab server"
        if scope.get("method") == "POST":
            kind = (_header(scope, b"content-type") or "").split(";")[0].strip().lower()
            if kind not in BODY_KINDS:
                return 415, f"a request's body is JSON (Content-Type: application/json), not {kind or 'none'}"
        return None


def _host_name(host: str) -> str:
    """``host`` of a Host header without its port (``[::1]:8100`` -> ``::1``)."""
    if host.startswith("["):
        return host[1:].split("]")[0]
    return host.rsplit(":", 1)[0] if ":" in host else host


def _header(scope: Scope, name: bytes) -> str | None:
    for key, value in scope.get("headers", []):
        if key == name:
            return str(value.decode("latin-1"))
    return None
