"""The console under abuse: stops first, floods held to a budget, refusals that change nothing,
nothing leaked, nothing lost on a signal, frames that are not commands, other hosts' names.

The twin runs as fast as it can unless a test says otherwise; tests wait for messages or the
loop's iterations, never for seconds.
"""

from __future__ import annotations

import asyncio
import gc
import json
import os
import signal
import subprocess
import sys
import threading
import zipfile
from io import BytesIO

import pytest
from starlette.testclient import TestClient

from arena.console.lanes import PER_ROUND, QUEUE_LIMIT
from arena.console.limits import BURST
from tests.arena.console.conftest import free_port, serve_on_a_port, stop_serving
from tests.arena.console.test_server import Reader, ask
from tests.conftest import sigint_at_its_default


def test_stop_all_goes_ahead_of_queued_plans_and_lands_within_a_tick(make_console, small_scenario):
    app = make_console(small_scenario, speed=1.0)
    with TestClient(app) as client, client.websocket_connect("/ws") as socket:
        ws = Reader(socket)
        ws.next("hello")
        assert ask(ws, {"type": "plan_all"}, 1)["ok"] and ask(ws, {"type": "start_all"}, 2)["ok"]
        ws.next("state", where=lambda s: all(r["state"] == "running" for r in s["robots"]))
        for k in range(5):  # five long plans (refused: the robots run) and a burst of battery asks
            ws.send({"type": "plan", "robot": 1, "goal": [0.3, 0.6], "nodes": 20000, "id": 10 + k})
        for k in range(40):
            ws.send({"type": "battery", "robot": 2, "id": 100 + k})
        before = ws.next("state")["iteration"]
        reply = ask(ws, {"type": "stop_all"}, 3)
        assert reply["ok"]
        # the stop ran at most one round after the newest state the page had seen
        assert reply["result"]["iteration"] - before <= 2, (before, reply)
        ws.next("state", where=lambda s: all(r["state"] == "routed" for r in s["robots"]))


def test_a_flood_of_commands_is_held_to_a_budget_and_every_one_is_answered(quiet_console):
    client, app = quiet_console
    with client.websocket_connect("/ws") as socket:
        ws = Reader(socket)
        ws.next("hello")
        sent = 3 * BURST
        for k in range(sent):
            ws.send({"type": "battery", "robot": 1, "id": k})
        replies = [ws.next("reply", where=lambda r, k=k: r["id"] == k) for k in range(sent)]
        limited = [r for r in replies if not r["ok"]]
        assert BURST <= sent - len(limited) < sent
        assert limited[0]["reason"].startswith("too many commands: at most 30 a second from one page")
        assert ask(ws, {"type": "stop_all"}, sent)["ok"]  # stops are never limited


def test_a_full_queue_refuses_at_once_and_says_so(quiet_console):
    client, app = quiet_console
    session = app.session
    from arena.console.messages import RobotCommand, StopAll

    held, hold = threading.Event(), threading.Event()
    session.lanes.queued.put(lambda: held.set() or hold.wait())  # the loop is held up on this one
    done: list = []  # futures in the order they finished
    try:
        assert held.wait(30), "the loop never took the call that holds it up"
        futures = [session.submit(RobotCommand(type="battery", robot=1)) for _ in range(QUEUE_LIMIT + 5)]
        refused = [f for f in futures if f.done() and f.exception() is not None]
        assert len(refused) == 5
        busy = f"busy: {QUEUE_LIMIT} commands are waiting for the loop"
        assert str(refused[0].exception()).startswith(busy)
        stop = session.submit(StopAll(type="stop_all"))
        for future in [f for f in futures if f not in refused] + [stop]:
            future.add_done_callback(done.append)
    finally:
        hold.set()
    assert "iteration" in stop.result(30)
    assert all(f.result(30) == {} for f in futures if f not in refused)
    # The stop went round the held-up queue: only the rest of the round the loop was held in ran first.
    assert done.index(stop) < PER_ROUND


def test_an_unknown_scenario_is_refused_and_the_mission_goes_on(console):
    client, app = console
    with client.websocket_connect("/ws") as socket:
        ws = Reader(socket)
        ws.next("hello")
        out = app.session.out
        reply = ask(ws, {"type": "scenario", "name": "no_such_scenario"}, 1)
        assert not reply["ok"] and "no_such_scenario" in reply["reason"]
        assert app.session.out == out
        assert ask(ws, {"type": "plan_all"}, 2)["ok"] and ask(ws, {"type": "start_all"}, 3)["ok"]


RESETS = 5
"""Enough for a leak to show past every allowance below: two threads a reset is 10, a mission
kept a reset some 27 % more of the heap frozen over the last three."""


def test_resets_leave_nothing_behind_and_each_mission_writes_its_results(console):
    """Threads counted by ``threading`` and from /proc (rerun's recording streams run native
    threads ``threading`` cannot see), and the frozen heap: each mission's loop freezes it
    (``Mission.settle_heap``), so a mission a reset ended must be collected before the next
    one freezes it in for good (28 MB a reset, kept)."""
    client, app = console
    with client.websocket_connect("/ws") as socket:
        ws = Reader(socket)
        ws.next("hello")
        assert ask(ws, {"type": "reset"}, 0)["ok"]  # the first reset's threads: started once
        threads = threading.active_count()
        native = len(os.listdir("/proc/self/task"))
        folders = [app.session.out]
        frozen = []
        for k in range(1, RESETS + 1):
            if frozen:
                ws.next("state")  # from this mission's loop: the heap is frozen
            frozen.append(gc.get_freeze_count())
            assert ask(ws, {"type": "plan_all"}, 100 + k)["ok"]
            assert ask(ws, {"type": "reset"}, k)["ok"]
            folders.append(app.session.out)
        # counted as the first was, as the next mission opens; its recording's one JPEG worker
        # starts with its first frame, which on a busy machine may come before the count (a
        # leak of one thread a reset would be 5)
        assert threading.active_count() <= threads + 1, [t.name for t in threading.enumerate()]
        # a pool may start a worker late (2 at most); a leak of two a reset would be 10
        assert len(os.listdir("/proc/self/task")) <= native + 2
    # a mission left behind each reset: some 22,000 objects (9 %) more frozen each time
    assert frozen[-1] < 1.1 * frozen[1], frozen
    for folder in folders[:-1]:
        summary = json.loads((folder / "summary.json").read_text())
        assert summary["ended_by"] == "reset"
        assert (folder / "robot_1.csv").is_file() and (folder / "recording.rrd").is_file()


def test_downloads_are_built_off_the_loop_and_ten_at_once_share_the_work(console):
    client, app = console
    with client.websocket_connect("/ws") as socket:
        ws = Reader(socket)
        ws.next("hello")
        assert ask(ws, {"type": "plan_all"}, 1)["ok"] and ask(ws, {"type": "start_all"}, 2)["ok"]
        before = ws.next("state")["iteration"]
        session = app.session
        futures = [session.download() for _ in range(10)]
        archives = [f.result(120) for f in futures]
        assert len({id(a) for a in archives}) <= 2  # one archive, or the one under way and the next
        names = zipfile.ZipFile(BytesIO(archives[0])).namelist()
        assert any(n.endswith("/summary.json") for n in names) and any(
            n.endswith("/robot_1.csv") for n in names
        )
        # meanwhile the loop went on
        assert ws.next("state", where=lambda s: s["iteration"] > before + 10)


def test_frames_that_are_not_commands_close_the_socket_with_the_code_that_says_why(quiet_console, caplog):
    client, app = quiet_console
    cases = [(b"\x00\x01binary", 1003), ("x" * 5000, 1009)]
    for frame, code in cases:
        with client.websocket_connect("/ws") as socket:
            ws = Reader(socket)
            ws.next("hello")
            if isinstance(frame, bytes):
                socket.send_bytes(frame)
            else:
                socket.send_text(frame)
            while True:
                message = socket.receive()
                if message["type"] == "websocket.close":
                    assert message["code"] == code
                    break
    closed = [r.getMessage() for r in caplog.records if "closed a WebSocket" in r.getMessage()]
    assert len(closed) == 2 and not any(r.exc_info for r in caplog.records)


def test_a_frame_that_is_not_utf8_ends_the_connection_in_one_line_with_no_traceback(
    make_console, small_scenario, capfd, caplog
):
    import websockets

    servers: list = []
    url = serve_on_a_port(make_console(small_scenario), servers)

    async def send_bad() -> None:
        async with websockets.connect(url.replace("http", "ws") + "/ws") as ws:
            await ws.recv()
            await ws.send(b"\xff\xfe{", text=True)
            with pytest.raises(websockets.ConnectionClosed):
                while True:
                    await ws.recv()

    try:
        asyncio.run(send_bad())
    finally:
        stop_serving(servers)
    lines = [r.getMessage() for r in caplog.records if "closed a WebSocket" in r.getMessage()]
    assert lines == ["console: closed a WebSocket (1007): a text frame that was not UTF-8"]
    assert "Traceback" not in capfd.readouterr().err


def test_a_local_console_answers_only_to_local_host_names(small_scenario, tmp_path):
    from arena.console.app import LOCAL_NAMES, create_app
    from arena.console.session import ConsoleOptions

    app = create_app(
        ConsoleOptions(scenario=small_scenario, speed=None, out_root=tmp_path), allowed_hosts=LOCAL_NAMES
    )
    with TestClient(app, base_url="http://127.0.0.1:8000") as client:
        assert client.get("/health").status_code == 200
        assert client.get("/health", headers={"host": "localhost:8000"}).status_code == 200
        assert client.get("/health", headers={"host": "[::1]:8000"}).status_code == 200
        rebound = client.get("/health", headers={"host": "attacker.example:8000"})
        assert rebound.status_code == 421 and "attacker.example" in rebound.text
        from starlette.websockets import WebSocketDisconnect

        with pytest.raises(WebSocketDisconnect) as closed:
            with client.websocket_connect("/ws", headers={"host": "attacker.example:8000"}) as ws:
                ws.receive()
        assert closed.value.code == 1008


@pytest.mark.parametrize(
    ("sig", "status", "ended_by"), [(signal.SIGTERM, 143, "terminate"), (signal.SIGINT, 130, "interrupt")]
)
def test_a_signal_ends_the_console_with_its_status_and_the_results_written(
    small, tmp_path, sig, status, ended_by
):
    import urllib.request

    port = free_port()
    argv = [
        sys.executable,
        "-m",
        "arena.cli",
        "console",
        str(small),
        "--port",
        str(port),
        "--out",
        str(tmp_path / "runs"),
    ]
    process = subprocess.Popen(
        argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=sigint_at_its_default
    )
    try:
        assert process.stdout is not None
        assert process.stdout.readline().startswith("console: http://127.0.0.1:")
        while True:  # up once the mission is
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{port}/health", timeout=30) as answer:
                    if json.loads(answer.read())["ready"]:
                        break
            except OSError:
                threading.Event().wait(0.1)
        process.send_signal(sig)
        _, err = process.communicate(timeout=60)
    finally:
        process.kill()
    assert process.returncode == status, err
    (folder,) = (tmp_path / "runs").iterdir()
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["ended_by"] == ended_by
    assert (folder / "robot_1.csv").is_file() and (folder / "table.png").is_file()
    assert "Traceback" not in err


def test_a_browser_that_does_not_read_is_told_in_the_close_frame_and_disconnected(quiet_console):
    """At the ASGI level, with a transport that takes the first frames and then no more (a
    browser that stopped reading), while the browser's commands keep coming."""
    client, app = quiet_console
    from arena.console.limits import OUTBOX_LIMIT

    async def connect() -> list[dict]:
        incoming: asyncio.Queue = asyncio.Queue()
        incoming.put_nowait({"type": "websocket.connect"})
        for k in range(OUTBOX_LIMIT + 100):
            command = {"type": "battery", "robot": 1, "id": k}
            incoming.put_nowait({"type": "websocket.receive", "text": json.dumps(command)})
        sent: list[dict] = []
        never = asyncio.Event()

        async def send(message: dict) -> None:
            sent.append(message)
            if message["type"] == "websocket.send" and len(sent) > 3:
                await never.wait()  # the browser reads no more

        scope = {
            "type": "websocket",
            "path": "/ws",
            "raw_path": b"/ws",
            "root_path": "",
            "scheme": "ws",
            "query_string": b"",
            "headers": [(b"host", b"testserver")],
            "client": ("127.0.0.1", 5000),
            "server": ("testserver", 80),
            "subprotocols": [],
        }
        await asyncio.wait_for(app(scope, incoming.get, send), 120)
        return sent

    sent = client.portal.call(connect)
    close = sent[-1]
    assert close["type"] == "websocket.close" and close["code"] == 1008
    assert close["reason"] == f"too slow: {OUTBOX_LIMIT} messages unread; reload the page"
    assert app.session.feed.watchers == 0


def test_another_port_s_page_cannot_ride_the_token_s_cookie_over_http(make_console, small_scenario):
    app = make_console(small_scenario, token="s3cret")
    with TestClient(app) as client:
        assert client.get("/?token=s3cret").status_code == 200  # the page sets the cookie
        assert client.get("/health").status_code == 200  # no browser headers: a script
        own = {"sec-fetch-site": "same-origin", "sec-fetch-mode": "cors"}
        assert client.get("/health", headers=own).status_code == 200
        for site in ("same-site", "cross-site"):  # another port of this host; another site
            ridden = client.get("/download", headers={"sec-fetch-site": site, "sec-fetch-mode": "no-cors"})
            assert ridden.status_code == 403 and "another site's page" in ridden.text
        followed = client.get("/", headers={"sec-fetch-site": "cross-site", "sec-fetch-mode": "navigate"})
        assert followed.status_code == 200  # a link followed to the console
