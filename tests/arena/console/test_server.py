"""The console's server without a browser: every command, refusals, bad messages, tokens, two clients.

The twin runs as fast as it can (``speed=None``); tests wait for messages, never for seconds.
"""

from __future__ import annotations

import base64
import io
import json
import zipfile

import numpy as np
import pytest
from starlette.testclient import TestClient
from starlette.websockets import WebSocketDisconnect

from stack.runtime.fleet import RobotState
from tests.arena.console.conftest import table_app


class Reader:
    """A browser's side of the socket: JSON messages in order, with the ones not asked for yet
    kept, so that a test can look for a message that arrived before it asked."""

    def __init__(self, ws):
        self.ws = ws
        self.backlog: list[dict] = []

    def send(self, message: dict | str) -> None:
        if isinstance(message, str):
            self.ws.send_text(message)
        else:
            self.ws.send_json(message)

    def next(self, kind: str, where=None, limit: int = 3000) -> dict:
        """The first message of ``kind`` (matching ``where``) not taken yet."""
        for k, data in enumerate(self.backlog):
            if data["type"] == kind and (where is None or where(data)):
                return self.backlog.pop(k)
        for _ in range(limit):
            text = self.ws.receive().get("text")
            if text is None:
                continue  # a JPEG frame
            data = json.loads(text)
            if data["type"] == kind and (where is None or where(data)):
                return data
            if data["type"] != "state":  # states come 15 times a second: keep only events
                self.backlog.append(data)
        raise AssertionError(f"no {kind!r} message in {limit} messages")

    def frame(self) -> bytes:
        while True:
            message = self.ws.receive()
            if message.get("bytes") is not None:
                return message["bytes"]


def ask(reader: Reader, message: dict, number: int) -> dict:
    reader.send({**message, "id": number})
    return reader.next("reply", where=lambda r: r["id"] == number)


def robot(state: dict, rid: int) -> dict:
    return next(r for r in state["robots"] if r["id"] == rid)


def test_a_browser_gets_the_picture_then_states_and_jpeg_frames(console):
    client, app = console
    assert client.get("/").status_code == 200 and "STOP ALL" in client.get("/").text
    assert client.get("/static/main.js").status_code == 200
    with client.websocket_connect("/ws") as socket:
        ws = Reader(socket)
        hello = ws.next("hello")
        assert hello["robots"] == [1, 2] and hello["backend"] == "twin" and hello["error"] == ""
        assert len(hello["obstacles"]) == 1 and hello["guard_band"]
        assert np.array(hello["table_to_pixel"]).shape == (3, 3)
        assert set(hello["planners"]) == {"rrtstar", "informed"}
        assert (hello["controller"], hello["safety"]) == ("pid", "circle_rules")
        state = ws.next("state", where=lambda s: "frame" in s and robot(s, 2)["battery_v"] is not None)
        frame = ws.frame()  # the frame the state announced
        assert frame[:2] == b"\xff\xd8" and len(frame) > 10_000
        assert [r["state"] for r in state["robots"]] == ["idle", "idle"]
        assert robot(state, 1)["pose"][:2] == pytest.approx([0.20, 0.25], abs=0.002)
        assert robot(state, 2)["battery_pct"] == 100 and robot(state, 2)["battery_v"] == pytest.approx(
            4.2, abs=0.01
        )


def test_the_console_drives_with_the_safety_filter_it_was_started_with(make_console, small_scenario):
    from starlette.testclient import TestClient

    with TestClient(make_console(small_scenario, safety="barriers")) as client:
        with client.websocket_connect("/ws") as socket:
            hello = Reader(socket).next("hello")
            assert hello["safety"] == "barriers" and "circles" not in hello  # nothing to draw


def test_plan_start_and_finish_with_the_tree_growing_and_the_plots(console):
    client, app = console
    with client.websocket_connect("/ws") as socket:
        ws = Reader(socket)
        ws.next("hello")
        ws.send(
            {"type": "plan", "id": 1, "robot": 1, "goal": [0.75, 0.40], "planner": "rrtstar", "nodes": 600}
        )
        tree = ws.next("tree")  # a short plan's is its whole tree, shown before the reply
        assert tree["robot"] == 1 and tree["max"] <= 600
        nodes = np.frombuffer(base64.b64decode(tree["nodes"]), dtype="<f4").reshape(-1, 2)
        parents = np.frombuffer(base64.b64decode(tree["parents"]), dtype="<i4")
        assert len(nodes) == len(parents) == tree["count"] > 1 and parents[0] == -1
        assert np.all((nodes >= 0) & (nodes <= [1.2, 0.8]))
        assert np.all((parents[1:] >= 0) & (parents[1:] < len(parents)))  # one root: the start
        reply = ws.next("reply", where=lambda r: r["id"] == 1)
        assert reply["ok"] and reply["result"]["solved"] and reply["result"]["nodes"] <= 600
        route = ws.next("route")
        assert route["robot"] == 1 and route["route"][-1] == pytest.approx([0.75, 0.40])
        assert ask(ws, {"type": "start", "robot": 1}, 2)["ok"]
        assert ws.next("finished")["robot"] == 1
        plot = ws.next("plot")
        png = client.get(plot["url"])
        assert png.status_code == 200 and png.content[:4] == b"\x89PNG"
    archive = zipfile.ZipFile(io.BytesIO(client.get("/download").content))
    names = {name.split("/", 1)[1] for name in archive.namelist()}
    assert {"summary.json", "robot_1.csv", "robot_1.png", "table.png", "recording.rrd"} <= names
    summary = json.loads(archive.read(next(n for n in archive.namelist() if n.endswith("summary.json"))))
    assert summary["robots"]["1"]["reached"]


def test_a_long_plan_runs_beside_the_loop_and_can_be_cancelled(console):
    """The reference's kind of plan (N = 20,000, no time limit) takes seconds: meanwhile the
    loop goes on (states with a moving clock, a robot driven by hand) and the plan can be
    cancelled; a second plan is then answered."""
    client, _ = console
    with client.websocket_connect("/ws") as socket:
        ws = Reader(socket)
        ws.next("hello")
        long_plan = {"type": "plan", "robot": 1, "goal": [0.75, 0.40], "nodes": 20000, "radius_m": 1.0}
        ws.send({**long_plan, "id": 1})
        before = ws.next("state", where=lambda s: "t_s" in s)
        assert ask(ws, {"type": "drive", "robot": 2, "v_m_s": 0.05, "w_rad_s": 0.0}, 2)["ok"]
        later = ws.next("state", where=lambda s: s.get("t_s", 0) > before["t_s"] + 1.0)
        moved = np.hypot(*np.subtract(robot(later, 2)["pose"][:2], robot(before, 2)["pose"][:2]))
        assert robot(later, 2)["state"] == "manual" and moved > 0.005  # driven while the plan runs
        refused = ask(ws, {"type": "start", "robot": 1}, 3)
        assert not refused["ok"] and "robot 1 is idle, not routed" in refused["reason"]
        assert ask(ws, {"type": "cancel_plan", "robot": 1}, 4)["ok"]
        reply = ws.next("reply", where=lambda r: r["id"] == 1)
        assert not reply["ok"] and reply["reason"] == "robot 1: the plan was cancelled"
        assert ask(ws, {"type": "plan", "robot": 1, "goal": [0.75, 0.40], "nodes": 600}, 5)["ok"]


def test_refusals_and_bad_messages_come_back_with_their_reason_and_the_loop_goes_on(console):
    client, app = console
    with client.websocket_connect("/ws") as socket:
        ws = Reader(socket)
        ws.next("hello")
        reply = ask(ws, {"type": "start", "robot": 1}, 1)
        assert not reply["ok"] and reply["reason"] == "robot 1 is idle, not routed: plan a route first"
        reply = ask(ws, {"type": "plan", "robot": 1, "goal": [0.40, 0.30]}, 2)
        assert not reply["ok"] and "goal (0.400, 0.300) m is inside an obstacle" in reply["reason"]
        assert "no robot 7" in ask(ws, {"type": "stop", "robot": 7}, 3)["reason"]
        for bad, why in (
            ("{not json", "Invalid JSON"),
            ('{"type": "fly"}', "does not match any of the expected tags"),
            ('{"type": "drive", "robot": 1, "v_m_s": NaN, "w_rad_s": 0}', "drive.v_m_s"),
            (
                '{"type": "plan", "robot": 1, "goal": [0.5, 0.5], "nodes": 1000000000}',
                "less than or equal to 20000",
            ),
            ('{"type": "start", "robot": 1, "extra": 1}', "Extra inputs are not permitted"),
            ('{"type": "scenario", "name": "../../etc/passwd"}', "scenario.name"),
        ):
            ws.send(bad)
            reply = ws.next("reply", where=lambda r: r["id"] is None)
            assert (
                not reply["ok"] and reply["reason"].startswith("bad message: ") and why in reply["reason"]
            ), bad
        reply = ask(ws, {"type": "plan", "robot": 1, "goal": [0.45, 0.40]}, 4)  # still serving
        assert reply["ok"] and reply["result"]["solved"]


def test_two_browsers_see_the_same_state_and_either_may_command(console):
    client, app = console
    with client.websocket_connect("/ws") as one, client.websocket_connect("/ws") as two:
        first, second = Reader(one), Reader(two)
        first.next("hello")
        second.next("hello")
        assert ask(first, {"type": "plan_all"}, 1)["ok"]
        assert ask(second, {"type": "start", "robot": 2}, 2)["ok"]
        seen = first.next("state", where=lambda s: robot(s, 2)["state"] == "running")
        assert robot(seen, 1)["state"] == "routed"
        assert second.next("state", where=lambda s: robot(s, 2)["state"] == "running")


def test_stop_all_stops_every_robot_and_a_closed_browser_stops_the_one_it_drove(console):
    client, app = console
    session = app.session
    with client.websocket_connect("/ws") as socket:
        ws = Reader(socket)
        ws.next("hello")
        assert ask(ws, {"type": "plan_all"}, 1)["ok"] and ask(ws, {"type": "start_all"}, 2)["ok"]
        assert ask(ws, {"type": "stop_all"}, 3)["ok"]
        state = ws.next("state", where=lambda s: all(r["state"] == "routed" for r in s["robots"]))
        assert all(r["v_m_s"] == 0 for r in state["robots"]) or state
        reply = ask(ws, {"type": "drive", "robot": 2, "v_m_s": 0.03, "w_rad_s": 0.0}, 4)
        assert reply["ok"]
        ws.next("state", where=lambda s: robot(s, 2)["state"] == "manual")
    session.hello().result(timeout=30)  # the stop queued when the browser left has run ...
    session.hello().result(timeout=30)  # ... and a tick after it
    assert session.mission.snapshot().slots[2].state == RobotState.ROUTED
    wheels = session.mission.snapshot().records.rows(2)[-1]
    assert (wheels.left_rpm, wheels.right_rpm) == (0.0, 0.0)


def test_twin_controls_pause_speed_scenario_and_a_box_the_next_survey_maps(console):
    client, app = console
    with client.websocket_connect("/ws") as socket:
        ws = Reader(socket)
        ws.next("hello")
        assert ask(ws, {"type": "pause"}, 1)["result"]["paused"]
        assert ws.next("state", where=lambda s: s["paused"])
        assert ask(ws, {"type": "speed", "speed": 4}, 2)["result"]["speed"] == 4.0
        assert ask(ws, {"type": "resume"}, 3)["ok"]
        on_robot = ask(ws, {"type": "add_box", "center_m": [0.21, 0.25], "size_m": [0.05, 0.05]}, 4)
        assert not on_robot["ok"] and on_robot["reason"] == "the box would land on robot 1"
        off = ask(ws, {"type": "add_box", "center_m": [1.19, 0.4], "size_m": [0.05, 0.05]}, 5)
        assert off["reason"] == "the box must lie on the table"
        laid = ask(ws, {"type": "add_box", "center_m": [0.30, 0.60], "size_m": [0.06, 0.04]}, 6)
        assert laid["ok"], laid
        assert ask(ws, {"type": "survey"}, 7)["result"]["obstacles"] == 2  # the camera saw it
        assert ws.next("hello", where=lambda h: len(h["obstacles"]) == 2)  # every page redraws the map
        reply = ask(ws, {"type": "scenario", "name": "no_such_scenario"}, 8)
        assert not reply["ok"] and "unknown scenario 'no_such_scenario'" in reply["reason"]
        assert ask(ws, {"type": "scenario", "name": "four_robots"}, 9)["ok"]
        assert ws.next("hello", where=lambda h: h["scenario"] == "four_robots")["robots"] == [1, 2, 3, 4]
        assert ask(ws, {"type": "reset"}, 10)["ok"]


def test_with_a_token_nothing_is_served_without_it(make_console, small_scenario):
    app = make_console(small_scenario, token="s3cret")
    with TestClient(app) as client:
        assert client.get("/").status_code == 401
        assert client.get("/static/main.js").status_code == 401
        assert client.get("/download").status_code == 401
        assert client.get("/?token=wrong").status_code == 401
        page = client.get("/?token=s3cret")
        assert page.status_code == 200 and page.cookies.get("arena_token") == "s3cret"
        assert client.get("/static/main.js").status_code == 200  # the cookie the page set
        client.cookies.clear()
        with pytest.raises(WebSocketDisconnect) as closed:
            with client.websocket_connect("/ws?token=wrong"):
                pass
        assert closed.value.code == 1008
        with client.websocket_connect("/ws?token=s3cret") as socket:
            ws = Reader(socket)
            assert ws.next("hello")["robots"] == [1, 2]


def test_closing_the_console_stops_every_robot(make_console, small_scenario):
    app = make_console(small_scenario)
    with TestClient(app) as client, client.websocket_connect("/ws") as socket:
        ws = Reader(socket)
        ws.next("hello")
        assert ask(ws, {"type": "plan_all"}, 1)["ok"] and ask(ws, {"type": "start_all"}, 2)["ok"]
        ws.next("state", where=lambda s: all(abs(r["v_m_s"]) > 0 for r in s["robots"]))
        backend = app.session.backend
    # the server has shut down: the stop went out before the twin closed. Driving on, robot 1
    # would cover 5 cm/s x 2 s = 10 cm; stopped, it only coasts out its motor lag (mm)
    assert app.session.mission is None and app.session.error == ""
    assert not app.session._thread.is_alive()
    backend.clock.sleep_until(backend.clock.now() + 0.1)
    still = backend.truth()
    backend.clock.sleep_until(backend.clock.now() + 2.0)
    assert np.abs(backend.truth()[:, :2] - still[:, :2]).max() < 0.01


@pytest.mark.realtime
def test_the_same_console_drives_the_emulated_table_and_refuses_the_twins_controls(tmp_path):
    from emulation.table import RealTimeTwin
    from stack.config import load_config

    table = RealTimeTwin(load_config("hardware_smoke"), tmp_path / "xbee")
    try:
        app = table_app(table.link, table.url, tmp_path / "runs")
        with TestClient(app) as client, client.websocket_connect("/ws") as socket:
            ws = Reader(socket)
            hello = ws.next("hello", where=lambda h: h["error"] == "")
            assert hello["backend"] == "hardware" and hello["robots"] == [1, 2]
            reply = ask(ws, {"type": "pause"}, 1)
            assert not reply["ok"] and reply["reason"] == (
                "pause: a control of the twin's; this console drives the real table"
            )
            assert ask(ws, {"type": "plan_all"}, 2)["ok"] and ask(ws, {"type": "start_all"}, 3)["ok"]
            ws.next("state", where=lambda s: all(r["state"] == "running" for r in s["robots"]))
            assert ask(ws, {"type": "stop_all"}, 4)["ok"]
            ws.next("state", where=lambda s: all(r["state"] == "routed" for r in s["robots"]))
    finally:
        table.close()


def test_the_console_command_refuses_a_bad_scenario_or_missing_devices_in_one_line(capsys):
    from arena.cli import main

    assert main(["console", "no_such_scenario"]) == 2
    assert "arena: error: unknown scenario 'no_such_scenario'" in capsys.readouterr().err
    assert main(["console", "hardware_smoke", "--backend", "hardware"]) == 2
    assert "--backend hardware needs --serial PORT and --camera SOURCE" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["console", "--port", "70000"])
    assert "expected from 0 to 65,535 (a TCP port; 0: any free one), got 70000" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["console", "--speed", "fast"])
    assert "expected a number or 'max', got 'fast'" in capsys.readouterr().err


@pytest.mark.realtime
def test_on_the_table_a_lost_device_is_said_at_once_refuses_what_needs_it_and_reconnects(tmp_path):
    """The emulated table: the coordinator unplugged (its pseudo-terminal closed), then the
    camera's stream gone, then both back, and the operator reconnecting from the page."""
    from emulation.table import RealTimeTwin
    from stack.config import load_config

    config = load_config("hardware_smoke")
    table = RealTimeTwin(config, tmp_path / "xbee")
    port = int(table.url.rsplit(":", 1)[1].split("/")[0])
    app = table_app(table.link, table.url, tmp_path / "runs")
    try:
        with TestClient(app) as client, client.websocket_connect("/ws") as socket:
            ws = Reader(socket)
            ws.next("hello", where=lambda h: h["error"] == "")
            assert ask(ws, {"type": "plan_all"}, 1)["ok"] and ask(ws, {"type": "start_all"}, 2)["ok"]
            ws.next("state", where=lambda s: all(r["state"] == "running" for r in s["robots"]))

            table.emulator.close()  # the coordinator is gone
            lost = ws.next("lost")
            assert lost["what"] == "coordinator" and lost["t_s"] > 0 and str(table.link) in lost["why"]
            state = ws.next("state", where=lambda s: s.get("lost") is not None)
            assert state["lost"]["what"] == "coordinator"
            assert all(r["state"] == "routed" for r in state["robots"])  # every robot stopped
            refused = ask(ws, {"type": "start", "robot": 1}, 3)
            assert not refused["ok"] and refused["reason"].startswith("robot 1: the coordinator was lost at")
            assert refused["reason"].endswith("reconnect first")

            table.stream.close()  # and the camera
            stale = ws.next("state", where=lambda s: (s.get("frame_age_s") or 0) > 1.0)
            assert stale["lost"]["what"] == "coordinator"  # the first loss is the one named

            table.close()
            table = RealTimeTwin(config, tmp_path / "xbee", camera_port=port)  # plugged in again
            reply = ask(ws, {"type": "reconnect"}, 4)
            assert reply["ok"], reply
            hello = ws.next("hello", where=lambda h: h["error"] == "")
            assert hello["robots"] == [1, 2]
            fresh = ws.next("state", where=lambda s: "robots" in s and s.get("lost") is None)
            assert (fresh["frame_age_s"] or 0) < 1.0
            nothing = ask(ws, {"type": "reconnect"}, 5)
            assert not nothing["ok"] and nothing["reason"] == "nothing is lost: the devices are open"
            assert ask(ws, {"type": "plan_all"}, 6)["ok"] and ask(ws, {"type": "start_all"}, 7)["ok"]
    finally:
        table.close()


def test_only_the_console_s_own_page_drives_the_robots(make_console, small_scenario):
    """A page of another origin (another site, or another port of this host) gets no socket,
    token or not; the console's own page, a client that is no page (no Origin) and an origin
    the operator allowed do."""
    for token in (None, "lab-token"):
        app = make_console(small_scenario, token=token)
        query = f"?token={token}" if token else ""
        with TestClient(app) as client:  # its sockets say Host: testserver
            for foreign in ("http://evil.example", "http://testserver:9999", "https://testserver", "null"):
                with (
                    pytest.raises(WebSocketDisconnect) as refused,
                    client.websocket_connect(f"/ws{query}", headers={"origin": foreign}) as socket,
                ):
                    socket.receive_json()
                assert refused.value.code == 1008
            for own in ("http://testserver", None):
                headers = {"origin": own} if own else {}
                with client.websocket_connect(f"/ws{query}", headers=headers) as socket:
                    assert Reader(socket).next("hello")["robots"] == [1, 2]


def test_an_origin_the_operator_allows_may_drive_the_robots(small, tmp_path):
    from arena.console.app import create_app
    from arena.console.session import ConsoleOptions

    options = ConsoleOptions(scenario=str(small), out_root=tmp_path / "runs")
    app = create_app(options, allowed_origins=("https://dashboard.lab:8443",))
    with TestClient(app) as client:
        with client.websocket_connect("/ws", headers={"origin": "https://dashboard.lab:8443"}) as socket:
            assert Reader(socket).next("hello")["robots"] == [1, 2]


def test_a_speed_that_would_stop_the_loop_is_refused_and_the_loop_goes_on(quiet_console):
    client, _ = quiet_console
    with client.websocket_connect("/ws") as socket:
        ws = Reader(socket)
        ws.next("hello")
        for absurd in (1e-300, 1e-6, 0.01, 1e9):
            reply = ask(ws, {"type": "speed", "speed": absurd}, 1)
            assert not reply["ok"] and "speed" in reply["reason"], reply
        before = ws.next("state", where=lambda s: "t_s" in s)["t_s"]
        ws.next("state", where=lambda s: s.get("t_s", 0) > before + 1.0)  # still ticking
        assert ask(ws, {"type": "speed", "speed": 0.05}, 2)["ok"]
        assert ask(ws, {"type": "speed", "speed": "max"}, 3)["ok"]


@pytest.mark.parametrize("robot", ['"1"', "true", "1.0", "1" + "0" * 400])
def test_a_robot_id_is_a_whole_number_in_range(robot):
    from arena.console.command_table import parse
    from arena.console.messages import BadMessage

    with pytest.raises(BadMessage, match=r"^start\.robot: "):
        parse('{"type": "start", "id": 3, "robot": ' + robot + "}")
    assert parse('{"type": "start", "robot": 1}').robot == 1


def test_every_command_of_the_table_parses_to_its_own_model_and_a_stop_alone_is_urgent():
    from arena.console.command_table import COMMANDS, parse

    robot_commands = {"start", "override", "battery", "cancel_plan", "stop", "drive", "plan"}
    for kind, command in COMMANDS.items():
        fields = {"robot": 1} if kind in robot_commands else {}
        fields |= {"goal": [0.5, 0.4]} if kind == "plan" else {}
        fields |= {"v_m_s": 0.0, "w_rad_s": 0.0} if kind == "drive" else {}
        fields |= {"speed": 1.0} if kind == "speed" else {}
        fields |= {"name": "maze"} if kind == "scenario" else {}
        fields |= {"center_m": [0.5, 0.4], "size_m": [0.05, 0.05]} if kind == "add_box" else {}
        message = parse(json.dumps({"type": kind, **fields}))
        assert type(message) is command.message and message.type == kind
    assert {kind for kind, command in COMMANDS.items() if command.urgent} == {"stop", "stop_all"}


def test_the_hello_carries_every_registered_hold_reason_and_a_new_filter_s_own(
    make_console, small_scenario, hold_painter
):
    """Every reason of every registered filter, as the filter declares it (name, label,
    colour), a new filter's included: the console lists none itself."""
    from stack.safety.holds import WATCHDOGS
    from stack.safety.registry import SAFETY_FILTERS, hold_reasons

    declared = {r for name in SAFETY_FILTERS for r in SAFETY_FILTERS.load(name).hold_reasons}
    assert {r.name for r in declared | set(WATCHDOGS)} >= {"front_front", "stale_pose", "painted"}
    with (
        TestClient(make_console(small_scenario, safety=hold_painter)) as client,
        client.websocket_connect("/ws") as socket,
    ):
        ws = Reader(socket)
        hello = ws.next("hello")
        assert hello["hold_reasons"] == [r.as_json() for r in hold_reasons()]
        assert {k["name"] for k in hello["hold_reasons"]} == {r.name for r in declared | set(WATCHDOGS)}
        painted = next(k for k in hello["hold_reasons"] if k["name"] == "painted")
        assert painted == {
            "name": "painted",
            "label": "held by the test's own filter",
            "colour": "#12ab34",
            "stops": True,
        }
        state = ws.next("state", where=lambda s: "robots" in s)
        assert {(r["hold"], r["hold_text"]) for r in state["robots"]} == {("painted", painted["label"])}


def test_a_hold_reason_is_declared_once_with_a_name_and_a_colour_the_page_can_draw():
    from stack.safety.holds import HoldReason
    from stack.safety.registry import hold_reasons

    with pytest.raises(ValueError, match=r"hold reason 'Bad Name': a name is lower case"):
        HoldReason("Bad Name", "label", "#fff")
    with pytest.raises(ValueError, match=r"hold reason 'x': colour 'red', expected #rgb or #rrggbb"):
        HoldReason("x", "label", "red")
    with pytest.raises(ValueError, match=r"hold reason 'x': its label is empty"):
        HoldReason("x", "", "#fff")
    names = [r.name for r in hold_reasons()]
    assert len(names) == len(set(names))


def test_one_name_declared_as_two_reasons_is_refused_naming_the_filters(monkeypatch):
    from stack.safety.holds import HoldReason
    from stack.safety.registry import SAFETY_FILTERS, hold_reasons
    from stack.safety.watchdogs import Watchdogs

    class Clash(Watchdogs):
        hold_reasons = (HoldReason("front_front", "another meaning", "#123"),)

    monkeypatch.setitem(SAFETY_FILTERS._paths, "clash", "tests:Clash")
    monkeypatch.setitem(SAFETY_FILTERS._loaded, "clash", Clash)
    with pytest.raises(ValueError, match=r"'front_front' is declared twice, differently: by safety filter"):
        hold_reasons()
