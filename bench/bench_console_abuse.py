"""The console under abuse: STOP ALL behind queued plans, and a flood of commands.

    python bench/bench_console_abuse.py [--code CHECKOUT] [--commands 20000] [--browsers 5]

Serves ``arena console four_robots`` (1x real time) as a process of its own and
connects as browsers do, over the WebSocket:

- **STOP ALL behind plans**: all four robots driving, five 20,000-node plans
  sent, then STOP ALL; the wall time to its reply (aim: within one control
  period, 33 ms), and the largest gap between two state messages meanwhile;
- **flood**: ``--browsers`` browsers each send ``--commands`` valid commands
  (battery asks) as fast as their sockets take them, and read what comes
  back; the twin's speed (simulated seconds per wall second, from the states'
  clocks) and the largest gap between states during the flood, the replies
  each browser got (and how many were refusals), and the server's resident
  memory before, at its peak, and after.

``--code`` runs the console of another checkout (the figures before a change).
Baseline, timed in the same run: ``python -c "import numpy, cv2"``.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from common import baseline_import_s, free_port  # noqa: E402


def start_console(code: Path, out: Path) -> tuple[subprocess.Popen, str]:
    port = free_port()
    env = {**os.environ, "PYTHONPATH": str(code)}
    argv = [
        sys.executable,
        "-m",
        "arena.cli",
        "console",
        "four_robots",
        "--port",
        str(port),
        "--out",
        str(out),
    ]
    process = subprocess.Popen(
        argv, cwd=code, env=env, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True
    )
    while True:
        try:
            with urllib.request.urlopen(f"http://127.0.0.1:{port}/health", timeout=60) as answer:
                if json.loads(answer.read())["ready"]:
                    return process, f"ws://127.0.0.1:{port}/ws"
        except OSError:
            time.sleep(0.1)


def end(process: subprocess.Popen) -> str:
    """SIGTERM, and how the console took it."""
    start = time.perf_counter()
    process.terminate()
    try:
        status = process.wait(60)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait()
        return "still running 60 s after SIGTERM: killed"
    return f"exit {status} {time.perf_counter() - start:.1f} s after SIGTERM"


def measured(code: Path, out: Path, job) -> dict:
    """``job(url, pid)``'s figures on a fresh console, and how it took SIGTERM after."""
    process, url = start_console(code, out)
    figures: dict = {}
    try:
        figures = asyncio.run(job(url, process.pid))
    finally:
        figures["sigterm"] = end(process)
    return figures


def rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


class States:
    """The states one browser saw: wall time and the twin's clock."""

    def __init__(self) -> None:
        self.seen: list[tuple[float, float, float]] = []
        self.closed = ""

    def add(self, message: dict) -> None:
        if message.get("type") == "state" and message.get("t_s") is not None:
            self.seen.append((time.perf_counter(), message["t_s"], message["wall_ms"] / 1e3))

    def between(self, start: float, end: float) -> tuple[float, float, float]:
        """(twin speed, largest gap between states received [s], largest gap between the
        server's stamps of the states received [s]) over the wall span."""
        inside = [s for s in self.seen if start <= s[0] <= end]
        if len(inside) < 2:
            return float("nan"), float("inf"), float("inf")
        speed = (inside[-1][1] - inside[0][1]) / (inside[-1][0] - inside[0][0])
        gap = max(b[0] - a[0] for a, b in zip(inside, inside[1:], strict=False))
        stamped = max(b[2] - a[2] for a, b in zip(inside, inside[1:], strict=False))
        return speed, gap, stamped


async def drain(ws, states: States, replies: dict, stop: asyncio.Event) -> None:
    import websockets

    try:
        while not stop.is_set():
            message = await ws.recv()
            if isinstance(message, bytes):
                continue
            data = json.loads(message)
            states.add(data)
            if data.get("type") == "reply":
                replies[data.get("id")] = data
    except websockets.ConnectionClosed as closed:
        states.closed = (
            f"{closed.rcvd.code} {closed.rcvd.reason}" if closed.rcvd else "closed, no close frame"
        )


async def ask(ws, replies: dict, message: dict, number: int, timeout_s: float = 120.0) -> tuple[dict, float]:
    sent = time.perf_counter()
    await ws.send(json.dumps({**message, "id": number}))
    while number not in replies:
        await asyncio.sleep(0.001)
        if time.perf_counter() - sent > timeout_s:
            raise TimeoutError(f"no reply to {message}")
    return replies[number], time.perf_counter() - sent


async def stop_behind_plans(url: str) -> dict:
    import websockets

    async with websockets.connect(url, max_size=None) as ws:
        states, replies, stop = States(), {}, asyncio.Event()
        reader = asyncio.create_task(drain(ws, states, replies, stop))
        await ask(ws, replies, {"type": "plan_all"}, 1)
        await ask(ws, replies, {"type": "start_all"}, 2)
        await asyncio.sleep(2.0)
        start = time.perf_counter()
        for k in range(5):
            plan = {"type": "plan", "robot": 1 + k % 4, "goal": [0.3, 0.6], "nodes": 20000, "id": 10 + k}
            await ws.send(json.dumps(plan))
        reply, took = await ask(ws, replies, {"type": "stop_all"}, 3)
        await asyncio.sleep(3.0)
        _, gap, _ = states.between(start, time.perf_counter())
        stop.set()
        reader.cancel()
        return {
            "stop_all_reply_ms": round(took * 1e3, 1),
            "ok": reply["ok"],
            "largest_state_gap_ms": round(gap * 1e3),
        }


async def flood(url: str, browsers: int, commands: int, pid: int) -> dict:
    import websockets

    watcher = await websockets.connect(url, max_size=None)
    states, replies, stop = States(), {}, asyncio.Event()
    reader = asyncio.create_task(drain(watcher, states, replies, stop))
    await ask(watcher, replies, {"type": "plan_all"}, 1)
    await ask(watcher, replies, {"type": "start_all"}, 2)
    await asyncio.sleep(2.0)
    before = rss_mb(pid)
    peak = [before]

    def sample() -> None:
        while not stop.is_set():
            peak[0] = max(peak[0], rss_mb(pid))
            time.sleep(0.05)

    sampler = threading.Thread(target=sample, daemon=True)
    sampler.start()

    async def one(k: int) -> dict:
        got: dict = {}
        try:
            async with websockets.connect(url, max_size=None) as ws:
                mine, done = States(), asyncio.Event()
                draining = asyncio.create_task(drain(ws, mine, got, done))
                for n in range(commands):
                    await ws.send(json.dumps({"type": "battery", "robot": 1 + n % 4, "id": n}))
                    if n % 50 == 0:  # a browser reads on a thread of its own: let the reader run
                        await asyncio.sleep(0)
                deadline = time.perf_counter() + 60
                while len(got) < commands and time.perf_counter() < deadline and not mine.closed:
                    await asyncio.sleep(0.05)
                done.set()
                draining.cancel()
        except websockets.ConnectionClosed as closed:
            mine.closed = str(closed)
        refused = sum(1 for r in got.values() if not r["ok"])
        limited = sum(1 for r in got.values() if not r["ok"] and r["reason"].startswith("too many"))
        return {"replies": len(got), "refused": refused, "rate_limited": limited, "closed": mine.closed}

    start = time.perf_counter()
    results = await asyncio.gather(*(one(k) for k in range(browsers)))
    end = time.perf_counter()
    await asyncio.sleep(5.0)
    speed, gap, stamped = states.between(start, end)
    stop.set()
    reader.cancel()
    await watcher.close()
    after = rss_mb(pid)
    return {
        "flood_s": round(end - start, 1),
        "twin_speed": round(speed, 2),
        "largest_state_gap_ms": round(gap * 1e3),
        "largest_state_gap_server_ms": round(stamped * 1e3),
        "browsers": results,
        "rss_before_mb": round(before),
        "rss_peak_mb": round(peak[0]),
        "rss_after_mb": round(after),
    }


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--code", type=Path, default=Path(__file__).resolve().parents[1])
    parser.add_argument("--commands", type=int, default=20000)
    parser.add_argument("--browsers", type=int, default=5)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as out:
        stopping = measured(args.code, Path(out) / "stop", lambda url, pid: stop_behind_plans(url))
        print(json.dumps({"stop_behind_plans": stopping}), flush=True)
        flooded = measured(
            args.code, Path(out) / "flood", lambda url, pid: flood(url, args.browsers, args.commands, pid)
        )
    figures = {
        "code": str(args.code),
        "baseline_import_numpy_cv2_s": round(baseline_import_s(), 3),
        "stop_behind_plans": stopping,
        "flood": flooded,
    }
    print(json.dumps(figures, indent=2))


if __name__ == "__main__":
    main()
