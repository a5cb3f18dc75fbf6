"""A long plan in the console on the emulated table: the loop's largest gap while it runs.

    python bench/bench_plan_beside_loop.py

The emulated table (``arena hardware emulate four_robots``, its own process: the
coordinator on a pseudo-terminal, the camera as an MJPEG stream at 30 frames/s)
and a console session on the hardware backend in this process. Robot 1 is driven
by hand the whole time, as an operator would, while robot 2 is planned to
(0.3, 0.6) with N = 20,000 and R = 1.0 (the reference's kind of setting). The gaps
between the loop's ticks (wall clock, each tick's end) are taken while the plan
runs, twice: planned beside the loop (the console's way), and planned on the
loop's own thread (the way it was, for comparison). Aim: the largest gap at most
two control periods (the camera's 33 ms).
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from common import free_port, report  # noqa: E402

from arena.console.command_table import parse  # noqa: E402
from arena.console.robot_commands import planner_params  # noqa: E402
from arena.console.session import ConsoleOptions, ConsoleSession  # noqa: E402
from stack.runtime.backend import BackendOptions  # noqa: E402
from stack.runtime.events import Ticked  # noqa: E402

PLAN = '{"type": "plan", "robot": 2, "goal": [0.3, 0.6], "nodes": 20000, "radius_m": 1.0}'


def emulate(folder: Path) -> tuple[subprocess.Popen, Path, str]:
    folder.mkdir(parents=True, exist_ok=True)
    link, port = folder / "xbee", free_port()
    argv = ["hardware", "emulate", "four_robots", "--link", str(link), "--camera-port", str(port)]
    process = subprocess.Popen([sys.executable, "-m", "arena.cli", *argv])
    deadline = time.monotonic() + 60
    while not link.exists():
        if time.monotonic() > deadline or process.poll() is not None:
            raise RuntimeError("the emulated table did not start")
        time.sleep(0.1)
    time.sleep(1.0)  # the stream's first frames
    return process, link, f"http://127.0.0.1:{port}/stream.mjpg"


def gaps_while_planning(session: ConsoleSession, beside: bool) -> tuple[np.ndarray, float]:
    """Tick gaps [s] while the plan runs, and the plan's wall time."""
    mission = session.mission
    assert mission is not None
    stamps: list[float] = []
    recording = threading.Event()

    def on_tick(_: Ticked) -> None:
        if recording.is_set():
            stamps.append(time.perf_counter())

    mission.bus.subscribe(on_tick, Ticked)
    driving = threading.Event()
    driving.set()

    def drive() -> None:  # an operator holding a key: a drive command every 100 ms
        while driving.is_set():
            session.submit(parse('{"type": "drive", "robot": 1, "v_m_s": 0.01, "w_rad_s": 0.3}'))
            time.sleep(0.1)

    driver = threading.Thread(target=drive, daemon=True)
    driver.start()
    time.sleep(1.0)
    recording.set()
    started = time.perf_counter()
    if beside:
        session.submit(parse(PLAN)).result(120)
    else:
        message = parse(PLAN)
        params = planner_params(mission.config, message)
        session.lanes.queued.put(lambda: mission.commands.plan(2, message.goal, params=params)).result(120)
    ended = time.perf_counter()
    took = ended - started
    recording.clear()
    driving.clear()
    driver.join()
    session.submit(parse('{"type": "stop_all"}')).result(10)
    return np.diff([started, *stamps, ended]), took  # a loop that stood still: one gap, the plan


def main() -> None:
    with tempfile.TemporaryDirectory(prefix="bench_plan_") as scratch:
        folder = Path(scratch)
        rows = []
        for beside in (True, False):
            emulator, link, url = emulate(folder / ("beside" if beside else "on-loop"))
            session = ConsoleSession(
                ConsoleOptions(
                    scenario="four_robots",
                    backend="hardware",
                    backend_options=BackendOptions(devices={"serial_port": str(link), "camera_source": url}),
                    out_root=folder / "runs",
                ),
                publish=lambda message: None,
            )
            try:
                session.start()
                session.ready.wait(60)
                gaps, took = gaps_while_planning(session, beside)
            finally:
                session.close()
                emulator.terminate()
                emulator.wait(30)
            how = "beside the loop (the console)" if beside else "on the loop's thread (before)"
            rows.append(
                (
                    f"plan {took:4.1f} s {how}",
                    f"{len(gaps) - 1} ticks, gap median {np.median(gaps) * 1e3:5.1f} ms, "
                    f"p99 {np.percentile(gaps, 99) * 1e3:6.1f} ms, largest {gaps.max() * 1e3:7.1f} ms "
                    f"= {gaps.max() / (1 / 30):.1f} camera periods",
                )
            )
    report("A 20,000-node plan (R = 1.0) in the console on the emulated table, robot 1 driven by hand", rows)


if __name__ == "__main__":
    main()
