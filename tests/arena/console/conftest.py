"""A console on a small twin scenario, served in-process (server tests) or on a port (browser tests)."""

from __future__ import annotations

import threading
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING

import pytest

from arena.console.app import ConsoleApp, create_app
from arena.console.session import ConsoleOptions
from tests.emulated_table import EmulatedTable, free_port

if TYPE_CHECKING:
    from lab.client import LabClient

PAGE_FRAME_HZ = 5.0
"""Frames a second the browser tests' consoles send their pages, where an operator's gets 15:
a Chromium with no GPU spends some 25 ms of CPU time on each frame it shows (4.4 CPU-s in 10 s
at 15 a second, 1.8 at 5), and what these tests check is what the page does, not its rate.
``bench/bench_console.py`` times the page at the rate an operator gets."""


@pytest.fixture
def small_scenario(small: Path) -> str:
    return str(small)


@pytest.fixture
def make_console(tmp_path: Path):
    """``make_console(scenario, token=None, speed=None, profile=None, safety=None, lab=None,
    frame_hz=15)`` -> the ASGI app (not yet started)."""

    def make(
        scenario: str,
        token: str | None = None,
        speed: float | None = None,
        profile: str | None = None,
        safety: str | None = None,
        lab: LabClient | None = None,
        frame_hz: float = ConsoleOptions.frame_hz,
    ) -> ConsoleApp:
        options = ConsoleOptions(
            scenario=scenario,
            profile=profile,
            speed=speed,
            out_root=tmp_path / "runs",
            safety=safety,
            frame_hz=frame_hz,
        )
        return create_app(options, token=token, lab=lab)

    return make


@pytest.fixture
def console(make_console, small_scenario):
    """(TestClient, app): the console on the small scenario, the twin as fast as it runs."""
    from starlette.testclient import TestClient

    app = make_console(small_scenario)
    with TestClient(app) as client:
        yield client, app


@pytest.fixture(scope="session")
def _one_quiet_console(tmp_path_factory) -> Iterator:
    """The console behind :func:`quiet_console`, paused between its tests."""
    from starlette.testclient import TestClient

    from tests.conftest import SMALL

    folder = tmp_path_factory.mktemp("quiet-console")
    scenario = folder / "small.toml"
    scenario.write_text(SMALL)
    app = create_app(ConsoleOptions(scenario=str(scenario), speed=None, out_root=folder / "runs"))
    with TestClient(app) as client:
        app.session.pacing.pause()
        yield client, app


@pytest.fixture
def quiet_console(_one_quiet_console) -> Iterator:
    """(TestClient, app): one console on the small scenario for the session, the twin as fast
    as it runs, for the tests that leave its mission as they found it (no page connected, its
    robots idle): they ask, flood and hold up its queue, but plan, drive, reset or switch
    nothing. Its simulated time runs on across tests (a battery drains): a test that needs a
    fresh mission, or changes it, takes :func:`console`, a console of its own. Paused between
    tests, so that it takes no core from the others."""
    client, app = _one_quiet_console
    app.session.pacing.speed = None
    app.session.pacing.resume()
    yield client, app
    app.session.pacing.pause()


def table_app(
    link: Path, camera_url: str, out_root: Path, frame_hz: float = ConsoleOptions.frame_hz
) -> ConsoleApp:
    """The console on the hardware backend (``hardware_smoke``) for an emulated table."""
    from stack.runtime.backend import BackendOptions

    options = ConsoleOptions(
        scenario="hardware_smoke",
        backend="hardware",
        backend_options=BackendOptions(devices={"serial_port": str(link), "camera_source": camera_url}),
        out_root=out_root,
        frame_hz=frame_hz,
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
    """``served(token=None, speed=None, scenario=None, profile=None, lab=None, safety=None)`` ->
    (base URL, app), served by uvicorn on a free port of 127.0.0.1 until the test ends, its
    frames at :data:`PAGE_FRAME_HZ`."""
    servers: list = []

    def serve(
        token: str | None = None,
        speed: float | None = None,
        scenario: str | None = None,
        profile: str | None = None,
        lab: LabClient | None = None,
        safety: str | None = None,
    ):
        app = make_console(
            scenario or small_scenario,
            token=token,
            speed=speed,
            profile=profile,
            lab=lab,
            safety=safety,
            frame_hz=PAGE_FRAME_HZ,
        )
        return serve_on_a_port(app, servers), app

    yield serve
    stop_serving(servers)


@pytest.fixture
def table_console(tmp_path: Path) -> Iterator:
    """``table_console(own_process=False)`` -> (base URL, app, table): the console on the
    hardware backend against the emulated table (``hardware_smoke``: the coordinator on a
    pseudo-terminal, the camera as an MJPEG stream, the twin in real time), served on a free
    port, its frames at :data:`PAGE_FRAME_HZ`; the table (:class:`EmulatedTable`) is stopped at
    the end."""
    servers: list = []
    tables: list[EmulatedTable] = []

    def serve(own_process: bool = False):
        table = EmulatedTable(tmp_path, own_process)
        tables.append(table)
        app = table_app(table.link, table.url, tmp_path / "runs", PAGE_FRAME_HZ)
        return serve_on_a_port(app, servers), app, table

    yield serve
    stop_serving(servers)
    for table in tables:
        table.stop()


@pytest.fixture
def hold_painter(monkeypatch) -> Iterator[str]:
    """A safety filter the console knows nothing of (:mod:`tests.arena.console.hold_painter`),
    registered for one test, as a new filter registers; its name."""
    from stack.safety.registry import SAFETY_FILTERS

    monkeypatch.setitem(SAFETY_FILTERS._paths, "hold_painter", "tests.arena.console.hold_painter:HoldPainter")
    yield "hold_painter"
    SAFETY_FILTERS._loaded.pop("hold_painter", None)
