"""A run's plots: what each costs, and what the plot worker costs a run.

    python bench/bench_plots.py

A robot's plot and the table's plot, drawn in this process (CPU time, medians of seven,
four robots' runs of 300 ticks). Then the plot worker's CPU time over its life for a run of
four robots (started, the four robots' plots and the table drawn), in fresh processes that
open five runs each (a lab worker, the test suite; ``arena run`` opens one): the first run's
worker, each later one's, and the forkserver's own (its imports, once a process). The
baseline is a fresh ``python -c "import numpy, cv2"``, timed in the same run.
"""

from __future__ import annotations

import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from common import baseline_import_s, median_seconds, report  # noqa: E402

ROBOTS, TICKS = 4, 300

WORKER_RUNS = """
import json, sys, tempfile
from pathlib import Path
sys.path.insert(0, {bench!r})
from bench_plots import process_cpu_s, records, table_plot

if __name__ == "__main__":
    import multiprocessing.forkserver as forkserver
    from run.plot_worker import PlotWorker

    run = records()
    table = table_plot(run)
    workers = []
    for _ in range({runs}):
        worker = PlotWorker()
        worker.finish(Path(tempfile.mkdtemp()), run, table)
        worker.wait()
        workers.append(sum(process_cpu_s(pid) for pid in worker.pids))
        worker.close()
    server = getattr(forkserver._forkserver, "_forkserver_pid", None)
    print(json.dumps({{"workers_s": workers, "forkserver_s": process_cpu_s(server) if server else 0.0}}))
"""


def process_cpu_s(pid: int) -> float:
    """A live process's own CPU time so far, its threads' together [s] (from /proc: a worker
    forked by the forkserver is its child, not ours, so the rusage of our children misses it)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def records():
    """Four robots' runs of :data:`TICKS` ticks, driving and turning."""
    from stack.runtime.records import RunRecords, TickRow

    rng = np.random.default_rng(3)
    out = RunRecords()
    for k in range(TICKS):
        t = k / 20
        for rid in range(1, ROBOTS + 1):
            heading = 0.3 * np.sin(t / 3 + rid)
            row = TickRow(
                t, 0.1 + 0.004 * k, 0.1 * rid, heading, heading, 0.3, 0.2, 0.1, 0.05,
                0.001 * rng.standard_normal(), 0.02, 0.1, 10.0 + rng.standard_normal(), 12.0, "running", "",
            )  # fmt: skip
            out.add(rid, row)
    return out


def table_plot(run):
    from run.plot_data import TablePlot
    from stack.config import load_config
    from stack.geometry import obstacle_outline

    config = load_config("four_robots")
    driven = {rid: np.column_stack([run.column(rid, "x_m"), run.column(rid, "y_m")]) for rid in run.robots()}
    routes = {rid: xy[[0, -1]] for rid, xy in driven.items()}
    obstacles = [obstacle_outline(o) for o in config.scenario.obstacles]
    return TablePlot(config, obstacles, None, routes, driven)


def worker_cpu_s(runs: int) -> dict:
    """The plot workers' CPU time, run after run, and the forkserver's (its imports), in a
    fresh process whose ``runs`` runs each draw their plots through a worker of their own."""
    code = WORKER_RUNS.format(bench=str(Path(__file__).parent), runs=runs)
    with tempfile.TemporaryDirectory() as elsewhere:  # not the checkout: its folder is no package root
        done = subprocess.run(
            [sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=elsewhere
        )
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    from run.plot_data import draw_robot, draw_table, robot_series

    baseline = baseline_import_s()
    run = records()
    table = table_plot(run)
    out = Path(tempfile.mkdtemp())
    robot_ms = 1e3 * median_seconds(
        lambda: draw_robot(out / "robot_1.png", 1, robot_series(run, 1)), clock=time.process_time
    )
    table_ms = 1e3 * median_seconds(lambda: draw_table(out / "table.png", table), clock=time.process_time)
    processes = [worker_cpu_s(5) for _ in range(3)]
    first = statistics.median(p["workers_s"][0] for p in processes)
    later = statistics.median(w for p in processes for w in p["workers_s"][1:])
    server = statistics.median(p["forkserver_s"] for p in processes)
    here = resource.getrusage(resource.RUSAGE_SELF)
    report(
        f"A run's plots ({ROBOTS} robots, {TICKS} ticks; CPU time)",
        [
            ("robot plot, drawn here", f"{robot_ms:.0f} ms"),
            ("table plot, drawn here", f"{table_ms:.0f} ms"),
            ("the worker of a process's first run", f"{first:.2f} s ({first / baseline:.1f}x the baseline)"),
            ("the worker of each later run", f"{later:.2f} s ({later / baseline:.1f}x)"),
            ("the forkserver, once a process", f"{server:.2f} s (none where the worker is spawned)"),
            ('baseline: python -c "import numpy, cv2"', f"{baseline:.3f} s of wall"),
            ("this process", f"{here.ru_utime + here.ru_stime:.1f} s of CPU"),
        ],
    )


if __name__ == "__main__":
    main()
