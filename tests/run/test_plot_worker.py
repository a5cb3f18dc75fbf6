"""The plot worker: every plot is written, by the worker or, when it breaks, by the run's
process; Ctrl-C does not reach it."""

from __future__ import annotations

import os
import signal

import numpy as np
import pytest

from run.plot_data import TablePlot
from run.plot_worker import PlotWorker
from stack.config import load_config
from stack.geometry import obstacle_outline
from stack.runtime.records import RunRecords, TickRow

CONFIG = load_config("four_robots")


def records(robots=(1, 2), ticks=90) -> RunRecords:
    out = RunRecords()
    for k in range(ticks):
        t = k / 30
        for rid in robots:
            out.add(
                rid,
                TickRow(
                    t,
                    0.1 * t,
                    0.2,
                    0.0,
                    0.0,
                    0.3,
                    0.2,
                    0.1,
                    0.05,
                    0.001,
                    0.02,
                    0.1,
                    10.0,
                    12.0,
                    "running",
                    "",
                ),
            )
    return out


def table(run: RunRecords) -> TablePlot:
    driven = {rid: np.column_stack([run.column(rid, "x_m"), run.column(rid, "y_m")]) for rid in run.robots()}
    return TablePlot(CONFIG, [obstacle_outline(o) for o in CONFIG.scenario.obstacles], None, {}, driven)


def written(out) -> set[str]:
    return {p.name for p in out.glob("*.png") if p.stat().st_size > 10_000}


@pytest.fixture
def worker():
    plots = PlotWorker()
    yield plots
    plots.close()


def test_a_robot_done_early_is_drawn_then_the_rest_at_the_end(worker, tmp_path):
    run = records()
    worker.robot(tmp_path, run, 2)
    worker.finish(tmp_path, run, table(run))
    worker.wait()
    assert written(tmp_path) == {"robot_1.png", "robot_2.png", "table.png"}
    assert worker.robots == {1, 2}


def test_plots_the_worker_cannot_draw_are_drawn_here(worker, tmp_path):
    run = records()
    worker.robot(tmp_path, run, 1)
    worker.wait()
    for pid in worker.pids:
        os.kill(pid, signal.SIGKILL)
    worker.finish(tmp_path, run, table(run))  # a broken pool: each plot falls back
    worker.wait()
    assert written(tmp_path) == {"robot_1.png", "robot_2.png", "table.png"}


def test_ctrl_c_is_for_the_run_not_the_worker(worker, tmp_path, caplog):
    run = records()
    worker.robot(tmp_path, run, 1)
    worker.wait()  # started and ready
    before = worker.pids
    for pid in before:
        os.kill(pid, signal.SIGINT)
    worker.finish(tmp_path, run, table(run))
    worker.wait()
    assert written(tmp_path) == {"robot_1.png", "robot_2.png", "table.png"}
    assert "plot worker failed" not in caplog.text  # drawn by the worker, not here
    assert worker.pids == before


ORPHANING = """
import os, sys
from run.plot_worker import PlotWorker
worker = PlotWorker()
worker.wait()
while not worker.pids:
    pass
print(worker.pids[0], flush=True)
os._exit(0)  # gone without closing it, as a killed run's process is
"""


def test_a_worker_whose_run_s_process_is_gone_ends_too():
    import subprocess
    import sys
    import time

    done = subprocess.run([sys.executable, "-c", ORPHANING], capture_output=True, text=True, timeout=120)
    pid = int(done.stdout.split()[0])
    deadline = time.monotonic() + 60  # a bound on a stuck test: the event is the pid's end
    while os.path.exists(f"/proc/{pid}") and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not os.path.exists(f"/proc/{pid}"), f"the plot worker {pid} outlived its run's process"
