"""A console on a small twin scenario, served in-process (server tests) or on a port (browser tests)."""

from __future__ import annotations

import socket
import subprocess
import sys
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
    """``make_console(scenario, token=None, speed=None, profile=None)`` -> the ASGI app (not yet
    started)."""

    def make(
        scenario: str,
        token: str | None = None,
        speed: float | None = None,
        profile: str | None = None,
        safety: str | None = None,
    ) -> ConsoleApp:
        options = ConsoleOptions(
            scenario=scenario, profile=profile, speed=speed, out_root=tmp_path / "runs", safety=safety
        )
        return create_app(options, token=token)

    return make


@pytest.fixture
def console(make_console, small_scenario):
    """(TestClient, app): the console on the small scenario, the twin as fast as it runs."""
    from starlette.testclient import TestClient

    app = make_console(small_scenario)
    with TestClient(app) as client:
        yield client, app


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def table_app(link: Path, camera_url: str, out_root: Path) -> ConsoleApp:
    """The console on the hardware backend (``hardware_smoke``) for an emulated table."""
    from stack.runtime.backend import BackendOptions

    options = ConsoleOptions(
        scenario="hardware_smoke",
        backend="hardware",
        backend_options=BackendOptions(serial_port=str(link), camera_source=camera_url),
        out_root=out_root,
    )
    return create_app(options)


def serve_on_a_port(app: ConsoleApp, servers: list) -> str:
    """Serve ``app`` with uvicorn on a free port of 127.0.0.1 once its mission is up; its base
    URL. ``servers`` collects what to stop at the end (:func:`stop_serving`)."""
    import uvicorn

    from arena.console.server import server_config

    port = free_port()
    server = uvicorn.Server(server_config(app, "127.0.0.1", port))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    servers.append((server, thread))
    assert app.session.ready.wait(60), "the console's mission did not come up"
    while not server.started:
        threading.Event().wait(0.01)
    return f"http://127.0.0.1:{port}"


def stop_serving(servers: list) -> None:
    for server, thread in servers:
        server.should_exit = True
        thread.join(30)


@pytest.fixture
def served(make_console, small_scenario) -> Iterator:
    """``served(token=None, speed=None, scenario=None, profile=None)`` -> (base URL, app), served by
    uvicorn on a free port of 127.0.0.1 until the test ends."""
    servers: list = []

    def serve(
        token: str | None = None,
        speed: float | None = None,
        scenario: str | None = None,
        profile: str | None = None,
    ):
        app = make_console(scenario or small_scenario, token=token, speed=speed, profile=profile)
        return serve_on_a_port(app, servers), app

    yield serve
    stop_serving(servers)


class EmulatedTable:
    """The emulated table for a console test: in this process (its parts reachable: the
    coordinator, the stream, the physics), or as ``arena hardware emulate`` in a process of
    its own, as the real devices are (what it printed once stopped: its watchdog stops)."""

    def __init__(self, folder: Path, own_process: bool) -> None:
        from stack.config import load_config

        self.config = load_config("hardware_smoke")
        self.link = folder / "xbee"
        self.own_process = own_process
        self.camera_port = free_port()
        self.url = f"http://127.0.0.1:{self.camera_port}/stream.mjpg"
        self.process: subprocess.Popen | None = None
        self.table = None
        self.start()

    def start(self) -> None:
        from hardware.table_emulator import RealTimeTwin

        if not self.own_process:
            self.table = RealTimeTwin(self.config, self.link, camera_port=self.camera_port)
            return
        argv = ["hardware", "emulate", "hardware_smoke", "--link", str(self.link)]
        argv += ["--camera-port", str(self.camera_port)]
        self.process = subprocess.Popen(
            [sys.executable, "-m", "arena.cli", *argv], stdout=subprocess.PIPE, text=True
        )
        assert self.process.stdout is not None
        for line in self.process.stdout:  # ready once it says where its camera is
            if line.startswith("camera:"):
                return
        raise AssertionError("the emulated table did not start")

    def kill(self) -> None:
        """Unplug everything at once: the process is killed (no goodbye on the line)."""
        assert self.process is not None
        self.process.kill()
        self.process.wait(30)

    def stop(self) -> str:
        """End it; what it printed as it stopped."""
        if self.table is not None:
            self.table.close()
            self.table = None
            return ""
        if self.process is None or self.process.poll() is not None:
            return ""
        self.process.terminate()
        out, _ = self.process.communicate(timeout=30)
        return out


@pytest.fixture
def table_console(tmp_path: Path) -> Iterator:
    """``table_console(own_process=False)`` -> (base URL, app, table): the console on the
    hardware backend against the emulated table (``hardware_smoke``: the coordinator on a
    pseudo-terminal, the camera as an MJPEG stream, the twin in real time), served on a free
    port; the table (:class:`EmulatedTable`) is stopped at the end."""
    servers: list = []
    tables: list[EmulatedTable] = []

    def serve(own_process: bool = False):
        table = EmulatedTable(tmp_path, own_process)
        tables.append(table)
        app = table_app(table.link, table.url, tmp_path / "runs")
        return serve_on_a_port(app, servers), app, table

    yield serve
    stop_serving(servers)
    for table in tables:
        table.stop()
