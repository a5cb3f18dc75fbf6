"""``arena sweep`` and ``arena report`` as a user meets them: one line for every mistake, and
a signal that keeps every finished row."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pyarrow.parquet as pq
import pytest

from arena.cli import main
from tests.arena.sweep.conftest import PLAN_SPEC
from tests.conftest import sigint_at_its_default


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


MISSIONS = """
[sweep]
name = "signal"
cell = "mission"
seeds = 12

[grid]
scenario = ["{scenario}"]
"""


@pytest.mark.parametrize(("sent", "status"), [("SIGINT", 130), ("SIGTERM", 143)])
def test_a_signal_keeps_every_finished_row_and_resume_runs_the_rest(write_spec, tmp_path, sent, status):
    out = tmp_path / "out"
    spec = write_spec(MISSIONS)
    command = [sys.executable, "-m", "arena.cli", "sweep", str(spec), "--out", str(out), "--workers", "2"]
    process = subprocess.Popen(
        [*command, "--no-progress"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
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
    kept = pq.read_table(table).num_rows
    assert 1 <= kept < 12
    assert "cells not run; --resume runs them" in printed
    resumed = subprocess.run(
        [*command, "--resume", "--no-progress"], capture_output=True, text=True, timeout=300
    )
    assert resumed.returncode == 0, resumed.stderr
    assert f"12 cells: {12 - kept} ran, {kept} kept from before, 0 failed" in resumed.stdout
    assert pq.read_table(table).num_rows == 12
