"""The operator console: what a browser sees and what watching costs the loop.

    python bench/bench_console.py

On ``four_robots`` with all four robots driving:
- at 1x real time with one Chromium watching: frame-to-browser latency (from
  the state message stamped just before the JPEG is sent to the frame decoded
  in the page), frames per second shown, and the server's CPU share (its
  process's CPU time over wall time, every thread);
- as fast as the loop runs ("max"): simulated seconds per wall second with no
  browser, one and two browsers, each on a fresh console from the same start
  (aim: watching costs at most 10 %).
Needs Debian's chromium.
"""

from __future__ import annotations

import logging
import shutil
import statistics
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from common import report  # noqa: E402

from arena.console.app import create_app  # noqa: E402
from arena.console.command_table import parse  # noqa: E402
from arena.console.session import ConsoleOptions  # noqa: E402

CHROMIUM = shutil.which("chromium")


def serve(speed: float | None, out: Path):
    import socket

    import uvicorn

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    app = create_app(ConsoleOptions(scenario="four_robots", speed=speed, out_root=out))
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    app.session.ready.wait(60)
    while not server.started:
        time.sleep(0.01)
    session = app.session
    session.submit(parse('{"type": "plan_all"}')).result(60)
    session.submit(parse('{"type": "start_all"}')).result(60)
    return f"http://127.0.0.1:{port}/", app, server, thread


def watch(browser, url: str, pages: int):
    opened = []
    for _ in range(pages):
        page = browser.new_page(viewport={"width": 1500, "height": 950})
        page.goto(url)
        page.wait_for_function("window.consoleStats.frames >= 3", timeout=60_000)
        opened.append(page)
    return opened


def real_time_factor(app, window_s: float) -> float:
    clock = app.session.mission.clock
    sim0, wall0 = clock.now(), time.perf_counter()
    time.sleep(window_s)
    return (clock.now() - sim0) / (time.perf_counter() - wall0)


def main() -> None:
    from playwright.sync_api import sync_playwright

    logging.disable(logging.WARNING)
    if CHROMIUM is None:
        print("bench_console: needs chromium (apt-get install chromium)")
        return
    out = Path(tempfile.mkdtemp())
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])

        url, app, server, thread = serve(1.0, out)
        (page,) = watch(browser, url, 1)
        page.evaluate("window.consoleStats.latencies = []")
        frames0 = page.evaluate("window.consoleStats.frames")
        cpu0, wall0 = time.process_time(), time.perf_counter()
        time.sleep(10.0)
        cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
        frames = page.evaluate("window.consoleStats.frames") - frames0
        latencies = np.array(page.evaluate("window.consoleStats.latencies"))
        page.close()
        server.should_exit = True
        thread.join(30)
        report(
            "console at 1x real time, four_robots driving, one Chromium watching (10 s)",
            [
                ("frame-to-browser latency p50", f"{np.percentile(latencies, 50):.1f} ms"),
                ("frame-to-browser latency p95", f"{np.percentile(latencies, 95):.1f} ms"),
                ("frames shown in the browser", f"{frames / wall:.1f} frames/s"),
                ("server CPU share (all its threads)", f"{100 * cpu / wall:.0f} % of one core"),
            ],
        )

        rows = []
        factors = {}
        for watchers in (0, 1, 2):
            samples = []
            for _ in range(2):
                url, app, server, thread = serve(None, out)
                pages = watch(browser, url, watchers)
                samples.append(real_time_factor(app, 6.0))
                for page in pages:
                    page.close()
                server.should_exit = True
                thread.join(30)
            factors[watchers] = statistics.median(samples)
        for watchers, factor in factors.items():
            ratio = factor / factors[0]
            rows.append((f"{watchers} browser(s) watching", f"{factor:.1f}x real time ({ratio:.2f} of none)"))
        report("console loop as fast as it runs (speed max), four_robots, median of 2 x 6 s", rows)
        browser.close()


if __name__ == "__main__":
    main()
