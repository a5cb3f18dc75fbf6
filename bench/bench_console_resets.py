"""The console over many resets: its threads (native ones counted) and its memory.

    python bench/bench_console_resets.py [--code CHECKOUT] [--resets 100] [--scenario four_robots]

Serves ``arena console SCENARIO`` as a process of its own and, over the WebSocket as a
browser does, plans every robot, starts them, waits for a few states and resets, again and
again. After the first reset (what is started once) and every tenth after it: the
process's threads, counted from ``/proc/<pid>/task`` (every thread, the native ones a
library starts as well as Python's: ``threading.enumerate()`` sees only the latter), and
its resident memory (``VmRSS``). A console that leaks nothing holds both flat.

``--code`` runs the console of another checkout (the figures before a change).
Baseline, timed in the same run: ``python -c "import numpy, cv2"`` (beside the wall time
of one reset cycle).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
import urllib.request
from collections import Counter
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from common import baseline_import_s, free_port, report  # noqa: E402

SETTLED = 10
"""Resets after which the console's caches are warm (allocator pools, imports, the planner's
and the renderer's buffers): memory gained after it is what a long run keeps gaining."""


def start_console(code: Path, scenario: str, out: Path) -> tuple[subprocess.Popen, str]:
    port = free_port()
    env = {**os.environ, "PYTHONPATH": str(code)}
    argv = [sys.executable, "-m", "arena.cli", "console", scenario, "--port", str(port), "--out", str(out)]
    process = subprocess.Popen(argv, cwd=code, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    while True:
        if process.poll() is not None:
            raise RuntimeError(f"the console exited with {process.returncode} before it was ready")
        try:
            with urllib.request.urlopen(f"http://127.0.0.1:{port}/health", timeout=60) as answer:
                if json.loads(answer.read())["ready"]:
                    return process, f"ws://127.0.0.1:{port}/ws"
        except OSError:
            time.sleep(0.1)


def threads(pid: int) -> int:
    return len(os.listdir(f"/proc/{pid}/task"))


def thread_names(pid: int) -> Counter:
    names: Counter = Counter()
    for task in os.listdir(f"/proc/{pid}/task"):
        try:
            names[Path(f"/proc/{pid}/task/{task}/comm").read_text().strip()] += 1
        except OSError:  # the thread ended meanwhile
            pass
    return names


def rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


class Browser:
    """One WebSocket, read until the reply asked for (states and frames skipped)."""

    def __init__(self, ws) -> None:
        self.ws = ws
        self.number = 0

    def ask(self, message: dict, timeout_s: float = 120.0) -> dict:
        self.number += 1
        self.ws.send(json.dumps({**message, "id": self.number}))
        deadline = time.perf_counter() + timeout_s
        while True:
            data = self.ws.recv(timeout=max(deadline - time.perf_counter(), 0.001))
            if isinstance(data, str):
                reply = json.loads(data)
                if reply.get("type") == "reply" and reply.get("id") == self.number:
                    if not reply["ok"]:
                        raise RuntimeError(f"{message['type']} refused: {reply.get('reason')}")
                    return reply

    def states(self, count: int, timeout_s: float = 60.0) -> None:
        deadline = time.perf_counter() + timeout_s
        seen = 0
        while seen < count:
            data = self.ws.recv(timeout=max(deadline - time.perf_counter(), 0.001))
            if isinstance(data, str) and json.loads(data).get("type") == "state":
                seen += 1


def cycle(browser: Browser) -> None:
    """What an operator does between two resets: plan, start, watch the robots go, reset."""
    browser.ask({"type": "plan_all"})
    browser.ask({"type": "start_all"})
    browser.states(3)
    browser.ask({"type": "reset"})


def main() -> None:
    from websockets.sync.client import connect

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--code", type=Path, default=Path(__file__).resolve().parents[1])
    parser.add_argument("--resets", type=int, default=100)
    parser.add_argument("--scenario", default="four_robots")
    args = parser.parse_args()

    baseline = baseline_import_s()
    with tempfile.TemporaryDirectory() as out:
        process, url = start_console(args.code.resolve(), args.scenario, Path(out))
        try:
            pid = process.pid
            rows = [("fresh console", f"{threads(pid):4d} threads  {rss_mb(pid):7.1f} MB")]
            with connect(url, max_size=None, open_timeout=60) as ws:
                browser = Browser(ws)
                cycle(browser)  # what the first reset starts once
                first_threads, first_rss = threads(pid), rss_mb(pid)
                rows.append(("after reset 1", f"{first_threads:4d} threads  {first_rss:7.1f} MB"))
                started = time.perf_counter()
                settled_rss = first_rss
                for k in range(2, args.resets + 1):
                    cycle(browser)
                    if k % 10 == 0 or k == args.resets:
                        rows.append((f"after reset {k}", f"{threads(pid):4d} threads  {rss_mb(pid):7.1f} MB"))
                    if k == SETTLED:
                        settled_rss = rss_mb(pid)
                per_cycle_s = (time.perf_counter() - started) / max(args.resets - 1, 1)
                last_threads, last_rss = threads(pid), rss_mb(pid)
                names = thread_names(pid)
        finally:
            process.terminate()
            process.wait(60)
    cycles = max(args.resets - 1, 1)
    rows += [
        ("threads gained per reset", f"{(last_threads - first_threads) / cycles:+.2f}"),
        ("memory gained per reset", f"{(last_rss - first_rss) / cycles:+.2f} MB"),
        ("one reset cycle (plan, start, 3 states, reset)", f"{per_cycle_s * 1e3:.0f} ms"),
        ('baseline: python -c "import numpy, cv2"', f"{baseline * 1e3:.0f} ms"),
        ("cycle / baseline", f"{per_cycle_s / baseline:.2f}"),
        ("threads at the end, by name", ", ".join(f"{n} x{c}" for n, c in names.most_common())),
    ]
    if args.resets > SETTLED:
        settled = (last_rss - settled_rss) / (args.resets - SETTLED)
        rows.insert(-4, (f"... from reset {SETTLED} on (caches warm)", f"{settled:+.2f} MB"))
    report(f"arena console {args.scenario}: {args.resets} resets ({args.code})", rows)


if __name__ == "__main__":
    main()
