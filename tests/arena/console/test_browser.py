"""The console in a real Chromium (Debian's, driven by Playwright): what an operator does.

The twin runs as fast as it can where a test waits for the mission (a route driven, robots
held), and in real time where it is about the page (a frame or a plan is all it needs: the
twin flat out would take a core from the browser), its frames sent to the page at
:data:`~tests.arena.console.conftest.PAGE_FRAME_HZ`; the tests wait for what the page shows
(Playwright's waits on the page's own state), never for a number of seconds. Screenshots of the main
states go to ``runs/screenshots/`` (not committed).
"""

from __future__ import annotations

import os
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.realtime

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
SHOTS = Path(__file__).resolve().parents[3] / "runs" / "screenshots"

if CHROMIUM is None:
    if os.environ.get("CI"):
        raise RuntimeError(
            "the browser tests need Debian's chromium: .ci/run installs it (apt-get install chromium)"
        )
    pytest.skip("no chromium on this machine (apt-get install chromium)", allow_module_level=True)

WAIT_MS = 60_000


@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        yield browser
        browser.close()


@pytest.fixture(scope="module")
def shared(tmp_path_factory):
    """(base URL, app): one console on the small scenario, the twin in real time, for the
    tests that only look at the page and send the mission nothing that changes it (a reset
    at most, which leaves it as a new console's), served until the module ends."""
    from arena.console.app import create_app
    from arena.console.session import ConsoleOptions
    from tests.arena.console.conftest import PAGE_FRAME_HZ, serve_on_a_port, stop_serving
    from tests.conftest import SMALL

    folder = tmp_path_factory.mktemp("shared-console")
    scenario = folder / "small.toml"
    scenario.write_text(SMALL)
    servers: list = []
    options = ConsoleOptions(
        scenario=str(scenario), speed=1.0, out_root=folder / "runs", frame_hz=PAGE_FRAME_HZ
    )
    app = create_app(options)
    yield serve_on_a_port(app, servers), app
    stop_serving(servers)


@pytest.fixture
def page(browser):
    context = browser.new_context(viewport={"width": 1500, "height": 950})
    page = context.new_page()
    errors: list[str] = []
    page.on("pageerror", lambda error: errors.append(str(error)))
    yield page
    context.close()
    assert errors == [], errors


def shot(page, name: str) -> None:
    SHOTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(SHOTS / f"{name}.png"))


def open_console(page, url: str) -> None:
    page.goto(url)
    page.wait_for_function("window.consoleStats.frames >= 3", timeout=WAIT_MS)


def robot_state(page, rid: int) -> str:
    return page.locator(f'#robots tr[data-robot="{rid}"] .state').inner_text()


def click_table(page, x_m: float, y_m: float) -> None:
    """Click the canvas where the table point (x, y) shows."""
    px, py = page.evaluate(
        """([x, y]) => {
            const m = window.consoleView.toCanvas([x, y]);
            const view = document.getElementById('view');
            const box = view.getBoundingClientRect();
            return [box.left + m[0] * box.width / view.width, box.top + m[1] * box.height / view.height];
        }""",
        [x_m, y_m],
    )
    page.mouse.click(px, py)


def test_the_page_shows_frames_and_the_table_under_the_mouse(page, shared):
    url, app = shared
    open_console(page, url)
    assert page.locator("#connection").inner_text() == "connected"
    assert robot_state(page, 1).startswith("idle") and robot_state(page, 2).startswith("idle")
    assert page.locator("#driving").inner_text() == "controller pid, safety circle_rules"
    click_table(page, 0.60, 0.60)
    text = page.locator("#cursor").inner_text()
    x, y = (float(v) for v in text.removeprefix("x ").removesuffix(" m").split(", y "))
    assert x == pytest.approx(0.60, abs=0.003) and y == pytest.approx(0.60, abs=0.003)
    shot(page, "console_start")


def test_through_a_webcams_lens_the_overlays_bend_with_the_frame(page, served):
    from stack.config import load_config
    from twin.camera_model import CameraModel

    url, app = served(profile="webcam")
    open_console(page, url)
    config = load_config(app.session.options.scenario, profile="webcam")
    points = [[0.05, 0.05], [1.15, 0.75], [0.60, 0.40], [0.20, 0.70]]  # the frame's corners bend most
    drawn = page.evaluate(
        """(points) => {
            const view = document.getElementById('view');
            const scale = view.width / window.consoleView.hello.image_px[0];
            return points.map((p) => window.consoleView.toCanvas(p).map((c) => c / scale));
        }""",
        points,
    )
    model = CameraModel(config.camera)
    # the page's table -> pixel mapping comes from the reference markers, the twin's from its pose
    assert np.abs(np.array(drawn) - model.project(np.array(points))).max() < 0.5
    straight = model.lens.undistort(model.project(np.array(points[:2])))
    assert np.abs(straight - model.project(np.array(points[:2]))).max() > 3  # the lens bends there
    click_table(page, 0.05, 0.05)
    text = page.locator("#cursor").inner_text()
    x, y = (float(v) for v in text.removeprefix("x ").removesuffix(" m").split(", y "))
    assert x == pytest.approx(0.05, abs=0.003) and y == pytest.approx(0.05, abs=0.003)
    assert page.input_value("#speed") == "max"  # the twin as fast as it runs
    shot(page, "console_webcam")


def test_click_start_and_goal_plan_start_and_the_plots_appear(page, served):
    url, app = served()
    open_console(page, url)
    page.select_option("#plan-robot", "1")
    page.check("input[name=click][value=start]")
    click_table(page, 0.20, 0.25)  # where robot 1 stands
    page.check("input[name=click][value=goal]")
    click_table(page, 0.30, 0.45)  # a short drive (0.22 m): its end, and the plot, come soon
    assert float(page.input_value("#start-y")) == pytest.approx(0.25, abs=0.003)
    assert float(page.input_value("#goal-x")) == pytest.approx(0.30, abs=0.003)
    page.click("#plan")
    page.wait_for_function(
        "document.getElementById('plan-result').textContent.startsWith('solved')", timeout=WAIT_MS
    )
    assert "m," in page.locator("#plan-result").inner_text()
    page.wait_for_function("window.consoleView.routes[1] !== undefined", timeout=WAIT_MS)
    route = page.evaluate("window.consoleView.routes[1].route")
    assert route[0] == pytest.approx([0.20, 0.25], abs=0.003) and route[-1] == pytest.approx(
        [0.30, 0.45], abs=0.003
    )
    shot(page, "console_planned")
    page.click('#robots tr[data-robot="1"] button[data-do="start"]')
    page.wait_for_selector('#plots img[data-robot="1"]', timeout=WAIT_MS)
    page.wait_for_function(
        "document.querySelector('#plots img[data-robot=\"1\"]').naturalWidth > 100", timeout=WAIT_MS
    )
    assert robot_state(page, 1).startswith("done")
    shot(page, "console_finished")


def test_manual_drive_moves_a_robot_and_releasing_the_key_stops_it(page, served):
    url, app = served(speed=1.0)  # real time: the keys are held for real milliseconds
    open_console(page, url)
    page.select_option("#drive-robot", "2")
    page.focus("#view")
    start_x = app.session.mission.view().robots[1].pose[0]
    page.keyboard.down("w")
    page.wait_for_function(
        "(r => r.state === 'manual' && r.v_m_s > 0)(window.consoleView.state.robots[1])",
        timeout=WAIT_MS,
    )
    page.keyboard.up("w")
    page.wait_for_function(
        "window.consoleView.state.robots[1].state === 'routed'"
        " || window.consoleView.state.robots[1].state === 'idle'",
        timeout=WAIT_MS,
    )
    page.wait_for_function("window.consoleView.state.robots[1].v_m_s === 0", timeout=WAIT_MS)
    assert app.session.mission.view().robots[1].pose[0] != pytest.approx(
        start_x, abs=1e-4
    )  # it did move (it faces -x)


def test_space_is_stop_all_and_a_refused_command_shows_its_reason(page, served):
    url, app = served(speed=1.0)
    open_console(page, url)
    page.click("#plan-all")
    page.wait_for_function("Object.keys(window.consoleView.routes).length === 2", timeout=WAIT_MS)
    page.click("#start-all")
    page.wait_for_function(
        "window.consoleView.state.robots.every(r => r.state === 'running')", timeout=WAIT_MS
    )
    page.focus("#view")
    page.keyboard.press("Space")
    page.wait_for_function(
        "window.consoleView.state.robots.every(r => r.state === 'routed')", timeout=WAIT_MS
    )
    page.click('#robots tr[data-robot="2"] button[data-do="override"]')
    message = page.locator("#message")
    message.filter(has_text="only a robot held by the monitor can be overridden").wait_for(timeout=WAIT_MS)
    assert "override refused: robot 2 is routed" in message.inner_text()
    shot(page, "console_refused")


def test_a_second_page_sees_the_same_state(browser, page, served):
    url, app = served(speed=1.0)
    open_console(page, url)
    other = browser.new_page()
    try:
        open_console(other, url)
        page.click("#plan-all")
        other.wait_for_function("Object.keys(window.consoleView.routes).length === 2", timeout=WAIT_MS)
        other.wait_for_function(
            "window.consoleView.state.robots.every(r => r.state === 'routed')", timeout=WAIT_MS
        )
    finally:
        other.close()


def test_a_wrong_token_is_refused(page, served):
    url, app = served(token="lab-token", speed=1.0)
    response = page.goto(url)
    assert response is not None and response.status == 401
    response = page.goto(url + "/?token=nope")
    assert response is not None and response.status == 401
    open_console(page, url + "/?token=lab-token")
    assert page.locator("#connection").inner_text() == "connected"


# ------------------------------------------------------- on the emulated table
def hold_drive(page, rid: int, key: str = "d") -> None:
    """Hold a drive key for robot ``rid`` on the table view (turning in place: it stays on the
    table however long the key is held)."""
    page.select_option("#drive-robot", str(rid))
    page.focus("#view")
    page.keyboard.down(key)


def test_on_the_table_a_long_plan_leaves_the_drive_and_the_clock_going(page, table_console, monkeypatch):
    """A plan of seconds (N = 20,000, R = 1.5) for robot 1 while robot 2 is driven by hand:
    the page's clock moves, robot 2 turns, and the radio sends it a command at least once
    within every firmware watchdog period the whole time (three seconds of it: then the plan
    is cancelled)."""
    import time

    from hardware.xbee_radio import XBeeRadio

    sent: list[float] = []
    send_one = XBeeRadio._send_one

    def stamped(radio, robot_id, message):
        if robot_id == 2:
            sent.append(time.monotonic())
        send_one(radio, robot_id, message)

    monkeypatch.setattr(XBeeRadio, "_send_one", stamped)
    url, app, table = table_console(own_process=True)
    open_console(page, url)
    page.wait_for_function("window.consoleView.state?.robots?.length === 2", timeout=WAIT_MS)
    page.select_option("#plan-robot", "1")
    page.check('input[name="click"][value="goal"]')
    click_table(page, 0.45, 0.30)  # behind the obstacle: the whole search, seconds of it
    page.fill("#nodes", "20000")
    page.fill("#radius", "1.5")
    page.fill("#time-limit", "")
    hold_drive(page, 2)
    page.click("#plan")
    page.focus("#view")
    page.wait_for_function("!document.getElementById('plan-cancel').disabled", timeout=WAIT_MS)
    planning_from = time.monotonic()
    clock = page.locator("#clock").inner_text()
    # while the plan runs: the page's clock moves, robot 2 turns under the held key
    page.wait_for_function(
        f"document.getElementById('clock').innerText !== {clock!r}"
        " && !document.getElementById('plan-cancel').disabled",
        timeout=WAIT_MS,
    )
    page.wait_for_function(
        "(r => r.state === 'manual' && Math.abs(r.w_rad_s) > 0)(window.consoleView.state.robots[1])"
        " && !document.getElementById('plan-cancel').disabled",
        timeout=WAIT_MS,
    )
    shot(page, "table-plan-while-driving")
    # the drive is watched over three seconds of the plan, or all of it if it ends first; a
    # plan still going then is cancelled (on a machine loaded on both cores it took minutes)
    running = "!document.getElementById('plan-cancel').disabled"
    while time.monotonic() < planning_from + 3.0 and page.evaluate(running):
        page.wait_for_timeout(100)
    if page.evaluate(running):
        page.click("#plan-cancel")
        page.focus("#view")
    page.wait_for_function(f"!({running})", timeout=WAIT_MS)
    planning_to = time.monotonic()
    page.keyboard.up("d")
    during = [t for t in sent if planning_from <= t <= planning_to]
    gaps = [b - a for a, b in zip([planning_from, *during], [*during, planning_to], strict=True)]
    assert max(gaps) < table.config.robot.firmware_watchdog_s, max(gaps)
    said = table.stop().strip()
    print(
        f"robot 2: {len(during)} commands in {planning_to - planning_from:.1f} s of planning, "
        f"largest gap {max(gaps) * 1e3:.0f} ms; the emulated table: {said}"
    )
    assert said.endswith(", 0 firmware watchdog stops"), said


def test_on_the_table_a_dead_coordinator_shows_its_banner_and_a_restart_reconnects(page, table_console):
    url, app, table = table_console(own_process=True)
    open_console(page, url)
    page.wait_for_function("window.consoleView.state?.robots?.length === 2", timeout=WAIT_MS)
    table.kill()  # the table's devices are gone: the coordinator's port and the camera's stream
    page.wait_for_selector("#lost:not([hidden])", timeout=WAIT_MS)
    assert page.locator("#lost-text").inner_text().startswith("coordinator lost at ")
    page.wait_for_function(
        "window.consoleView.state.robots.every((r, k) =>"
        " document.querySelectorAll('#robots tbody tr .state')[k].textContent.includes('coordinator lost'))",
        timeout=WAIT_MS,
    )
    page.wait_for_selector("#stale:not([hidden])", timeout=WAIT_MS)
    assert page.locator("#stale").inner_text().startswith("no camera frame for ")
    shot(page, "table-coordinator-lost")
    table.start()  # plugged in again
    page.click("#reconnect")
    page.wait_for_selector("#lost", state="hidden", timeout=WAIT_MS)
    page.wait_for_selector("#stale", state="hidden", timeout=WAIT_MS)
    page.click("#plan-all")
    every_routed = "window.consoleView.state.robots.every(r => r.state === 'routed')"
    page.wait_for_function(every_routed, timeout=WAIT_MS)
    page.click("#start-all")
    page.wait_for_function(
        "window.consoleView.state.robots.every(r => r.state === 'running' || r.state === 'done')",
        timeout=WAIT_MS,
    )


def test_on_the_table_a_dead_camera_marks_the_view_stale_and_stops_the_robots(page, table_console):
    url, app, table = table_console()
    open_console(page, url)
    page.wait_for_function("window.consoleView.state?.robots?.length === 2", timeout=WAIT_MS)
    page.click("#plan-all")
    every_routed = "window.consoleView.state.robots.every(r => r.state === 'routed')"
    page.wait_for_function(every_routed, timeout=WAIT_MS)
    page.click("#start-all")
    page.wait_for_function(
        "window.consoleView.state.robots.every(r => r.state === 'running')", timeout=WAIT_MS
    )
    table.table.stream.close()  # the camera's stream is gone; the radio is not
    page.wait_for_selector("#stale:not([hidden])", timeout=WAIT_MS)
    page.wait_for_selector("#lost:not([hidden])", timeout=WAIT_MS)
    assert page.locator("#lost-text").inner_text().startswith("camera lost at ")
    page.wait_for_function(
        "window.consoleView.state.robots.every(r => r.state === 'routed')", timeout=WAIT_MS
    )
    shot(page, "table-camera-lost")


def test_a_page_of_another_origin_cannot_drive_the_robots(page, shared, tmp_path):
    """A page served from another port of this host opens the console's socket and asks for a
    pause: the socket is refused before any message, and the twin runs on."""
    import http.server
    import threading

    url, app = shared
    (tmp_path / "index.html").write_text(
        "<script>const ws = new WebSocket('" + url.replace("http", "ws") + "/ws');"
        "window.seen = [];"
        "ws.onopen = () => ws.send(JSON.stringify({type: 'pause', id: 1}));"
        "ws.onmessage = (e) => window.seen.push(e.data);"
        "ws.onclose = (e) => { window.closed = e.code; };</script>"
    )
    handler = lambda *a, **k: http.server.SimpleHTTPRequestHandler(*a, directory=str(tmp_path), **k)  # noqa: E731
    other = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    threading.Thread(target=other.serve_forever, daemon=True).start()
    try:
        page.goto(f"http://127.0.0.1:{other.server_address[1]}/index.html")
        page.wait_for_function("window.closed !== undefined", timeout=WAIT_MS)
        assert page.evaluate("window.seen") == []  # not even the hello
        assert app.session.pacing.paused is False
    finally:
        other.shutdown()


def test_a_swarm_has_a_tile_per_robot_and_lists_only_the_pinned(page, served, tmp_path):
    """Twenty robots sent across a circle under the circle rules: the motion section shows a
    tile per robot, red once held, and the table only the one clicked; the 190 crossings are
    the first 16 and a count."""
    swarm = tmp_path / "swarm.toml"
    swarm.write_text(
        'include = "shipped:arena.toml"\n[scenario]\nname = "swarm"\n'
        "[scenario.antipodal]\nrobots = 20\nradius_m = 0.35\ncentre_xy_m = [0.6, 0.4]\n"
        "[planner]\nnodes = 500\n"  # an open table: straight routes, no 3000-node trees needed
    )
    url, app = served(scenario=str(swarm))
    open_console(page, url)
    assert page.locator("#fleet-tiles span").count() == 20
    assert page.locator("#fleet-summary").inner_text() == "20 robots: 20 idle"
    assert page.locator("#robots tbody tr:not(.hidden)").count() == 0
    page.click('#fleet-tiles span[data-robot="7"]')
    page.wait_for_function(
        "document.querySelectorAll('#robots tbody tr:not(.hidden)').length === 1", timeout=WAIT_MS
    )
    assert robot_state(page, 7).startswith("idle")
    page.click("#plan-all")
    page.wait_for_function("Object.keys(window.consoleView.routes).length === 20", timeout=WAIT_MS)
    page.click("#start-all")
    page.wait_for_function(
        "document.querySelectorAll('#fleet-tiles span.state-held').length > 5", timeout=WAIT_MS
    )
    assert "held" in page.locator("#fleet-summary").inner_text()
    assert page.locator("#robots tbody tr:not(.hidden)").count() == 1  # robot 7 alone
    crossings = page.locator("#crossings li")
    assert crossings.count() == 17 and crossings.last.inner_text() == "and 174 more"
    shot(page, "console_swarm")


FLEET_POLICY = Path(__file__).parents[3] / "lab" / "examples" / "fleet_policy" / "policy.onnx"
"""The policy trained on FleetNavigate, as it ships (its manifest beside it)."""
STILL = "def step(obs):\n    return {}\n"
"""A lab program that keeps every robot where it is: its run lasts its whole duration."""


def test_the_lab_panel_lists_the_queue_shows_a_running_job_live_cancels_it_and_fetches_results(
    page, served, tmp_path
):
    """A lab server on the twin behind the console: a job that runs its whole duration is
    watched in the view, frame after frame, then cancelled from the panel; the next job, the
    shipped fleet policy (FleetNavigate's), runs to its end and its results download from
    the panel."""
    import tarfile

    from lab.client import LabClient
    from tests.lab.test_check import head_on
    from tests.lab.test_server import Server, wait_for

    server = Server(tmp_path / "lab").start()
    try:
        client = LabClient(server.url)
        url, _ = served(lab=client, speed=1.0)
        still = tmp_path / "still.py"
        still.write_text(STILL)
        long_job = client.submit(still, head_on(tmp_path), {"duration_s": 300.0})["id"]
        short_job = client.submit(FLEET_POLICY, head_on(tmp_path), {"duration_s": 10.0})["id"]
        open_console(page, url)
        row = page.locator(f'#lab-jobs tr[data-job="{long_job}"]')
        row.locator("td.state-running").wait_for(timeout=WAIT_MS * 3)  # after its check
        assert page.locator(f'#lab-jobs tr[data-job="{short_job}"] td.state-queued').count() == 1
        # its place and when it should start, the lab's forecast (the 300 s job before it) to the
        # minute, as the panel last polled it
        queued = client.status(short_job)
        place = page.locator(f'#lab-jobs tr[data-job="{short_job}"] td.place').inner_text()
        shown = re.fullmatch(r"(\d+), starts in about (\d+) min", place)
        assert shown and int(shown[1]) == queued["position"], (place, queued)
        assert abs(int(shown[2]) - queued["eta_s"] / 60) <= 1.5, (place, queued)
        row.locator("button[data-do=watch]").click()
        page.wait_for_function("window.consoleStats.lab.frames >= 3", timeout=WAIT_MS)
        assert page.locator("#lab-watch-text").inner_text().startswith(f"lab job {long_job} live: t = ")
        shot(page, "console_lab_watching")
        row.locator("button[data-do=cancel]").click()
        row.locator("td.state-cancelled").wait_for(timeout=WAIT_MS)
        page.wait_for_function("document.getElementById('lab-watching').hidden", timeout=WAIT_MS)
        assert page.locator("#message").inner_text().startswith(f"lab job {long_job} ended: cancelled")
        finished = wait_for(client, short_job)
        assert finished["state"] == "done", finished
        assert "2/2 robots reached their goals" in finished["reason"] and "0 contacts" in finished["reason"]
        done = page.locator(f'#lab-jobs tr[data-job="{short_job}"]')
        done.locator("td.state-done").wait_for(timeout=WAIT_MS)
        with page.expect_download() as download:
            done.locator("a", has_text="results").click()
        archive = tmp_path / "results.tar.gz"
        download.value.save_as(archive)
        assert download.value.suggested_filename == f"job-{short_job}.tar.gz"
        with tarfile.open(archive) as tar:
            names = set(tar.getnames())
        assert {"program.onnx", "program.toml", "check.json", "results/summary.json"} <= names
        assert "results/camera.webm" in names
    finally:
        server.stop()


def failures(page) -> list[str]:
    """What went wrong for the page from now on: requests that failed or were answered with an
    error status, and the errors its console logged."""
    seen: list[str] = []
    page.on("requestfailed", lambda request: seen.append(f"failed: {request.method} {request.url}"))
    page.on(
        "response",
        lambda response: (
            response.status >= 400
            and seen.append(f"{response.status}: {response.request.method} {response.url}")
        ),
    )
    page.on("console", lambda message: message.type == "error" and seen.append(f"console: {message.text}"))
    return seen


def test_without_a_lab_the_page_asks_nothing_of_it_and_no_request_fails(page, shared):
    url, _ = shared
    seen = failures(page)
    open_console(page, url)
    assert page.evaluate("window.consoleView.hello.lab") is False
    page.click("#reset")  # a new mission, a new hello: still no lab
    page.locator("#message", has_text="reset").wait_for(timeout=WAIT_MS)
    frames = page.evaluate("window.consoleStats.frames")
    page.wait_for_function(f"window.consoleStats.frames >= {frames + 3}", timeout=WAIT_MS)
    assert page.locator("#lab").is_hidden()
    assert page.evaluate("window.consoleStats.lab.polls") == 0
    assert seen == []


LAYOUT = """() => {
  // every button shown: on the window, or in a scrolling panel that is itself on the window;
  // no button cut by its panel's sides, none on another
  const vw = document.documentElement.clientWidth, vh = document.documentElement.clientHeight;
  const problems = [];
  const page = document.scrollingElement;
  const [wider, taller] = [page.scrollWidth - vw, page.scrollHeight - vh];
  if (wider > 0) problems.push(`the page is ${wider} px wider than the window`);
  if (taller > 0) problems.push(`the page is ${taller} px taller than the window`);
  const name = (b) => {
    const row = b.closest("tr[data-robot]");
    return `"${b.textContent.trim()}"${row ? ` of robot ${row.dataset.robot}` : ""}`;
  };
  const buttons = [...document.querySelectorAll("button")].filter((b) => b.getClientRects().length > 0);
  const boxes = buttons.map((b) => [b, b.getBoundingClientRect()]);
  for (const [b, r] of boxes) {
    if (r.left < 0 || r.right > vw) problems.push(`${name(b)} runs off the window: x ${r.left}-${r.right}`);
    let panel = null;
    for (let a = b.parentElement; a && a !== document.body; a = a.parentElement) {
      const style = getComputedStyle(a), box = a.getBoundingClientRect();
      if (style.overflowX !== "visible" && (r.left < box.left - 0.5 || r.right > box.right + 0.5)) {
        problems.push(`${name(b)} is cut by the side of ${a.id || a.tagName}`);
      }
      if (style.overflowY === "auto" || style.overflowY === "scroll") panel ??= a;
    }
    const frame = panel === null ? { top: 0, bottom: vh } : panel.getBoundingClientRect();
    if (panel !== null && (frame.top < 0 || frame.bottom > vh)) {
      problems.push(`the panel ${panel.id || panel.tagName} of ${name(b)} runs off the window`);
    }
    if (panel === null && (r.top < 0 || r.bottom > vh)) problems.push(`${name(b)} is off the window`);
  }
  for (let i = 0; i < boxes.length; i++) {
    for (let j = i + 1; j < boxes.length; j++) {
      const [a, p] = boxes[i], [b, q] = boxes[j];
      const w = Math.min(p.right, q.right) - Math.max(p.left, q.left);
      const h = Math.min(p.bottom, q.bottom) - Math.max(p.top, q.top);
      if (w > 0.5 && h > 0.5) problems.push(`${name(a)} overlaps ${name(b)}`);
    }
  }
  const view = document.getElementById("view").getBoundingClientRect();
  return { problems, buttons: buttons.length, view: [view.left, view.right, view.top, view.bottom, vw, vh] };
}"""


@pytest.mark.parametrize("size", [(1280, 720), (1024, 768)], ids=["laptop", "tablet"])
def test_on_a_laptop_and_a_tablet_every_button_is_on_the_screen_and_none_overlaps(browser, served, size):
    width, height = size
    context = browser.new_context(viewport={"width": width, "height": height})
    page = context.new_page()
    errors: list[str] = []
    page.on("pageerror", lambda error: errors.append(str(error)))
    try:
        url, _ = served(scenario="four_robots", speed=1.0)
        open_console(page, url)
        page.click("#plan-all")  # the crossings listed, the robots' rows filled
        page.wait_for_function("document.querySelectorAll('#crossings li').length > 0", timeout=WAIT_MS)
        page.wait_for_function("document.querySelectorAll('#robots tbody tr').length === 4", timeout=WAIT_MS)
        layout = page.evaluate(LAYOUT)
        assert layout["problems"] == [], layout
        assert layout["buttons"] >= 1 + 3 + 4 * 4 + 1 + 4  # STOP ALL, planning, the robots', start all, twin
        left, right, top, bottom, vw, vh = layout["view"]
        assert right <= vw and bottom <= vh and right - left >= 0.45 * vw, layout["view"]  # the view, whole
        survey = page.locator("#survey")  # the last of the controls: reached by scrolling their panel
        survey.scroll_into_view_if_needed()
        box = survey.bounding_box()
        assert box is not None and box["y"] >= 0 and box["y"] + box["height"] <= height, box
        assert page.locator("#stop-all").bounding_box()["y"] >= 0  # STOP ALL stays on the screen
        shot(page, f"console_{width}x{height}")
    finally:
        context.close()
    assert errors == [], errors


def test_a_robot_is_drawn_in_the_colour_of_a_reason_only_the_hello_names(page, served, hold_painter):
    """A filter the page has never heard of holds every robot for a reason of its own: the
    robot's circles are drawn in the colour the hello gives for it."""
    url, _ = served(safety=hold_painter, speed=1.0)
    open_console(page, url)
    page.wait_for_function(
        "window.consoleView.state?.robots?.every(r => r.hold === 'painted')", timeout=WAIT_MS
    )
    assert page.evaluate("window.consoleView.holdColours.painted") == "#12ab34"
    frames = page.evaluate("window.consoleStats.frames")
    page.wait_for_function(f"window.consoleStats.frames >= {frames + 2}", timeout=WAIT_MS)
    found = page.evaluate(
        """() => {
            // the right-most point of robot 1's front circle, and the pixels round it
            const robot = window.consoleView.state.robots[0];
            const [x, y, phi] = robot.pose;
            const circles = window.consoleView.hello.circles;
            const centre = [x + circles.front_m * Math.cos(phi), y + circles.front_m * Math.sin(phi)];
            const [u, v] = window.consoleView.toCanvas([centre[0] + circles.radius_m, centre[1]]);
            const view = document.getElementById('view');
            const [left, top] = [Math.round(u) - 4, Math.round(v) - 4];
            const pixels = view.getContext('2d').getImageData(left, top, 9, 9).data;
            let best = 1e9;
            for (let k = 0; k < pixels.length; k += 4) {
                const [r, g, b] = [pixels[k], pixels[k + 1], pixels[k + 2]];
                const d = Math.abs(r - 0x12) + Math.abs(g - 0xab) + Math.abs(b - 0x34);
                best = Math.min(best, d);
            }
            return best;
        }"""
    )
    assert found <= 24, found  # a stroke of the painted colour crosses there
