"""A console on a small twin scenario, served in-process (server tests) or on a port (browser tests)."""

from __future__ import annotations

import socket
import threading
from collections.abc import Iterator
from pathlib import Path

import pytest

from arena.console.app import ConsoleApp, create_app
from arena.console.session import ConsoleOptions


@pytest.fixture
def small_scenario(small: Path) -> str:
    return str(small)


@pytest.fixture
def make_console(tmp_path: Path):
    """``make_console(scenario, token=None, speed=None)`` -> the ASGI app (not yet started)."""

    def make(scenario: str, token: str | None = None, speed: float | None = None) -> ConsoleApp:
        options = ConsoleOptions(scenario=scenario, speed=speed, out_root=tmp_path / "runs")
        return create_app(options, token=token)

    return make


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def served(make_console, small_scenario) -> Iterator:
    """``served(token=None, speed=None, scenario=None)`` -> (base URL, app), served by uvicorn on a
    free port of 127.0.0.1 until the test ends."""
    import uvicorn

    servers = []

    def serve(token: str | None = None, speed: float | None = None, scenario: str | None = None):
        app = make_console(scenario or small_scenario, token=token, speed=speed)
        port = free_port()
        server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning"))
        thread = threading.Thread(target=server.run, daemon=True)
        thread.start()
        servers.append((server, thread))
        assert app.session.ready.wait(60), "the console's mission did not come up"
        while not server.started:
            threading.Event().wait(0.01)
        return f"http://127.0.0.1:{port}", app

    yield serve
    for server, thread in servers:
        server.should_exit = True
        thread.join(30)
