"""``arena sweep`` and ``arena report`` as a user meets them: one line for every mistake, and
a signal that keeps every finished row."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from arena.cli import main
from tests.arena.sweep.conftest import PLAN_SPEC
from tests.conftest import sigint_at_its_default

ROOT = Path(__file__).resolve().parents[3]
PATH = [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]


def error_line(capsys) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    return err.strip()


def test_a_sweep_writes_its_table_and_report(write_spec, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["sweep", str(write_spec()), "--out", str(out), "--workers", "2", "--no-progress"]) == 0
    printed = capsys.readouterr().out
    assert "12 cells: 12 ran, 0 kept from before, 0 failed" in printed
    assert {"results.parquet", "results.csv", "report.md", "spec.json"} <= {p.name for p in out.iterdir()}
    assert main(["report", str(out)]) == 0
    reported = capsys.readouterr().out
    verdict, _, rest = reported.partition(": more nodes, shorter routes (cost_m ")
    assert verdict in ("- holds", "- does not hold", "- does not hold: within the seeds' spread"), reported
    assert "paired over 3 seeds" in rest
    assert reported.endswith(f"report: {out / 'report.md'}\n")


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (
            ["sweep", "no_such_spec"],
            "arena: error: unknown sweep spec 'no_such_spec'; known: controllers,",
        ),
        (
            ["sweep", "rrt_nodes", "--resume"],
            "arena: error: --resume needs --out: the folder of the sweep to continue",
        ),
        (["report", "."], "arena: error: .: not a sweep folder (No such file or directory: spec.json)"),
    ],
)
def test_mistakes_are_one_line_and_exit_status_2(args, expected, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(args) == 2
    assert error_line(capsys).startswith(expected)


def test_numbers_out_of_range_are_refused_before_any_work(capsys):
    for args, expected in (
        (["sweep", "rrt_nodes", "--workers", "0"], "argument --workers: expected from 1 to 1,024, got 0"),
        (["run", "maze", "--duration", "nan"], "argument --duration: expected a finite number, got nan"),
        (["run", "maze", "--duration", "-3"], "argument --duration: expected a positive number, got -3"),
        (
            ["hardware", "emulate", "--link", "x", "--camera-port", "70000"],
            "expected from 0 to 65,535 (a TCP port",
        ),
        (
            ["hardware", "emulate", "--link", "x", "--loss", "1.5"],
            "expected a probability from 0 to 1, got 1.5",
        ),
        (["console", "--port", "-1"], "expected from 0 to 65,535"),
        (["twin", "drive", "--duration", "inf"], "expected a finite number, got inf"),
    ):
        with pytest.raises(SystemExit) as exit_info:
            main(args)
        assert exit_info.value.code == 2
        assert expected in capsys.readouterr().err, args


def test_a_bad_spec_and_a_used_folder_are_refused(write_spec, tmp_path, capsys):
    bad = write_spec(PLAN_SPEC.replace('"planner.nodes" = [300, 600]', '"planner.nodes" = [300, "many"]'))
    assert main(["sweep", str(bad)]) == 2
    assert "grid.planner.nodes: values of one type expected" in error_line(capsys)
    used = tmp_path / "used"
    used.mkdir()
    (used / "notes.txt").write_text("mine")
    assert main(["sweep", str(write_spec()), "--out", str(used)]) == 2
    assert error_line(capsys).endswith(
        "the folder holds files of another run (--resume continues the sweep in it)"
    )
    assert [p.name for p in used.iterdir()] == ["notes.txt"]


HELD = """
[sweep]
name = "signal"
cell = "held"
seeds = 12

[grid]
scenario = ["{scenario}"]
"""
"""Seed 0's cell returns at once, every other is held (:mod:`tests.arena.sweep.held_cells`)."""


@pytest.mark.parametrize(("sent", "status"), [("SIGINT", 130), ("SIGTERM", 143)])
def test_a_signal_keeps_every_finished_row_and_resume_runs_the_rest(
    write_spec, tmp_path, capsys, monkeypatch, sent, status
):
    """A real process and a real signal, sent once the table holds seed 0's row and every
    other cell is held running or queued: the workers stopped, that one row kept; the resume
    (in this process, the held cells replaced by quick ones) runs the other eleven."""
    from arena.sweep.cells.registry import CELL_KINDS

    out = tmp_path / "out"
    spec = write_spec(HELD)
    arguments = ["sweep", str(spec), "--out", str(out), "--workers", "2", "--no-progress"]
    process = subprocess.Popen(
        [sys.executable, "-m", "tests.arena.sweep.held_cells", *arguments],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=ROOT,
        env={**os.environ, "PYTHONUNBUFFERED": "1", "PYTHONPATH": os.pathsep.join([str(ROOT), *PATH])},
        preexec_fn=sigint_at_its_default,
    )
    table = out / "results.parquet"
    deadline = time.monotonic() + 240  # a bound on a stuck test only: the event is the table
    while not table.exists() and process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    process.send_signal(getattr(signal, sent))
    printed, errors = process.communicate(timeout=120)
    assert process.returncode == status, errors
    assert "Traceback" not in errors
    assert [(row["seed"], row["value"]) for row in pq.read_table(table).to_pylist()] == [(0, 0.0)]
    assert "11 cells not run; --resume runs them" in printed
    monkeypatch.setitem(CELL_KINDS._paths, "held", "tests.arena.sweep.held_cells:QUICK")
    monkeypatch.setattr(CELL_KINDS, "_loaded", {})
    assert main([*arguments, "--resume"]) == 0
    assert "12 cells: 11 ran, 1 kept from before, 0 failed" in capsys.readouterr().out
    assert [row["value"] for row in pq.read_table(table).to_pylist()] == [float(s) for s in range(12)]
