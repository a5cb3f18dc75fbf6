"""Helpers for the benchmarks: medians of repeated timings, printed as a table, the baseline
they are given beside, and a free port for a server a benchmark starts."""

from __future__ import annotations

import socket
import statistics
import subprocess
import sys
import time
from collections.abc import Callable


def baseline_import_s() -> float:
    """A fresh ``python -c "import numpy, cv2"``, timed."""
    start = time.perf_counter()
    subprocess.run([sys.executable, "-c", "import numpy, cv2"], check=True)
    return time.perf_counter() - start


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def median_seconds(
    run: Callable[[], object],
    repeats: int = 7,
    warmup: int = 1,
    clock: Callable[[], float] = time.perf_counter,
) -> float:
    """Median time of ``run()`` over ``repeats`` calls, after ``warmup`` calls: wall time, or
    this process's CPU time with ``clock=time.process_time``."""
    for _ in range(warmup):
        run()
    samples = []
    for _ in range(repeats):
        started = clock()
        run()
        samples.append(clock() - started)
    return statistics.median(samples)


def report(title: str, rows: list[tuple[str, str]]) -> None:
    print(f"\n{title}")
    width = max(len(name) for name, _ in rows)
    for name, value in rows:
        print(f"  {name:<{width}}  {value}")
