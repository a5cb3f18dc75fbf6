"""A full seeded ``arena run`` on camera feedback, short; and its failure exit status."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest
import rerun.chunk

from arena.cli import main


def test_a_small_run_reaches_the_goals_and_writes_every_result(small, tmp_path, capsys):
    out = tmp_path / "run"
    assert (
        main(["run", str(small), "--out", str(out), "--seed", "1", "--no-progress", "--record-every", "30"])
        == 0
    )
    assert "small: 2/2 robots reached their goals" in capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text())
    assert summary["feedback"] == "camera"
    assert summary["fleet"]["all_reached"] and summary["fleet"]["contacts"] == []
    assert {rid: stop["confirmed"] for rid, stop in summary["stops"].items()} == {"1": True, "2": True}
    for rid in ("1", "2"):
        robot = summary["robots"][rid]
        assert robot["reached"] and robot["time_to_goal_s"] > 0
        assert robot["driven_length_m"] >= 0.9 * robot["planned_length_m"]
        assert robot["ise_position_m2s"] >= 0 and robot["total_variation_rpm"] > 0
    with (out / "robot_1.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) > 30 and {"t_s", "heading_error_rad", "left_rpm", "monitor"} <= set(rows[0])
    for name in ("table.png", "robot_1.png", "robot_2.png"):
        assert (out / name).stat().st_size > 10_000
    chunks = list(rerun.chunk.RrdReader(out / "recording.rrd").stream())
    entities = {str(c.entity_path) for c in chunks}
    assert {
        "/camera/image",
        "/table/robots/truth",
        "/table/routes/1",
        "/table/routes/2",
        "/table/trees/1",
        "/robots/heading_error_deg",
    } <= entities
    # the series go in as columns a second at a time, and every tick's sample is there
    samples = sum(c.num_rows for c in chunks if str(c.entity_path) == "/robots/left_rpm" and not c.is_static)
    assert samples == len(rows)


def test_time_running_out_fails_the_run_with_a_non_zero_status(small, tmp_path, capsys):
    out = tmp_path / "short"
    # on ground truth: the camera's survey is no part of running out of time
    argv = ["run", str(small), "--out", str(out), "--duration", "2", "--feedback", "truth"]
    assert main([*argv, "--no-progress", "--rerun", "off"]) == 1
    summary = json.loads((out / "summary.json").read_text())
    assert summary["robots"]["1"]["state"] == "failed"
    assert "time ran out" in summary["robots"]["1"]["reason"]


@pytest.mark.parametrize(
    ("setting", "error"),
    [
        # reference markers of 5 mm (4 px): the camera sees the table, but nothing to calibrate it by
        (
            "[markers]\nreference_marker_m = 0.005\n",
            "arena: error: survey failed after 90 frames: the table is not calibrated "
            "(fewer than two reference markers seen)",
        ),
        (
            "[camera]\ncenter_xy_m = [3.0, 3.0]\n",
            "arena: error: the twin's camera does not see the whole table",
        ),
    ],
    ids=["no reference marker found", "a camera beside the table"],
)
def test_a_survey_that_cannot_see_the_table_is_one_line_and_exit_status_2(
    small, tmp_path, capsys, setting, error
):
    blind = tmp_path / "blind.toml"
    blind.write_text(f'include = "{small.as_posix()}"\n{setting}')
    out = tmp_path / "blind"
    assert main(["run", str(blind), "--out", str(out), "--no-progress", "--rerun", "off"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(error)


ENCLOSED = "".join(
    f'[[scenario.obstacles]]\nkind = "rect"\ncenter_m = [{x}, {y}]\nsize_m = [{w}, {h}]\n'
    for x, y, w, h in (
        (0.55, 0.21, 0.20, 0.02),
        (0.55, 0.39, 0.20, 0.02),
        (0.46, 0.30, 0.02, 0.20),
        (0.64, 0.30, 0.02, 0.20),
    )
)
"""Four walls round robot 1's goal (0.55, 0.30): a room nothing outside reaches."""


def test_a_run_in_which_no_robot_can_reach_its_goal_fails_and_says_why(small, tmp_path, capsys):
    """Robot 1's goal sits in a walled room; robot 2 is given no goal: nothing to drive."""
    walled = tmp_path / "walled.toml"
    text = small.read_text().replace("goal_xy_m = [0.70, 0.45]\n", "")
    walled.write_text(text + ENCLOSED)
    out = tmp_path / "walled"
    assert main(["run", str(walled), "--out", str(out), "--no-progress", "--rerun", "off"]) == 1
    printed = capsys.readouterr().out
    # the camera sees the room's outline as one dark shape: its inside is mapped as obstacle
    assert "robot 1 failed: no route: goal (0.550, 0.300) m is inside an obstacle" in printed
    assert "0/1 robots reached their goals" in printed
    summary = json.loads((out / "summary.json").read_text())  # strict JSON: no NaN, no Infinity
    assert summary["complete"] and summary["ended_by"] == "finished"
    assert summary["fleet"]["all_reached"] is False


@pytest.mark.realtime
@pytest.mark.parametrize(
    ("sent", "status", "ended_by"), [("SIGINT", 130, "interrupt"), ("SIGTERM", 143, "terminate")]
)
def test_a_signal_ends_the_run_with_every_robot_stopped_and_its_results_written(
    tmp_path, sent, status, ended_by
):
    """A real process and a real signal, sent once the robots drive."""
    import signal
    import subprocess
    import sys

    from tests.conftest import run_until_robots_start

    out = tmp_path / "run"
    process = run_until_robots_start(["run", "four_robots", "--out", str(out), "--no-progress"])
    process.send_signal(getattr(signal, sent))
    rest, errors = process.communicate(timeout=120)
    assert process.returncode == status, errors
    assert "Traceback" not in errors
    assert f"ended by {ended_by}" in rest
    summary = json.loads((out / "summary.json").read_text())
    assert summary["complete"] is False and summary["ended_by"] == ended_by
    assert (out / "table.png").is_file()
    assert not any(h["end_s"] is None for h in summary["holds"])
    assert all(stop["confirmed"] for stop in summary["stops"].values()) and len(summary["stops"]) == 4
    # the recording is closed whole, and no worker process (the planner's pool, forked with
    # the run's command line) outlives the run
    rerun_cli = Path(sys.executable).with_name("rerun")
    verified = subprocess.run(
        [str(rerun_cli), "rrd", "verify", str(out / "recording.rrd")], capture_output=True
    )
    assert verified.returncode == 0, verified.stderr
    left = []
    for cmdline in Path("/proc").glob("[0-9]*/cmdline"):
        try:
            if str(out).encode() in cmdline.read_bytes():
                left.append(cmdline.parent.name)
        except OSError:
            continue
    assert not left, f"processes of the run still alive: {left}"


def test_a_run_never_writes_into_another_runs_folder(small, tmp_path, capsys):
    used = tmp_path / "used"
    used.mkdir()
    (used / "summary.json").write_text("{}")
    assert main(["run", str(small), "--out", str(used), "--no-progress", "--rerun", "off"]) == 2
    assert "--out " + str(used) + ": the folder holds files of another run (--force writes over them)" in (
        capsys.readouterr().err
    )
    assert (used / "summary.json").read_text() == "{}"  # nothing was touched


def test_default_run_folders_are_new_even_in_the_same_second(tmp_path):
    from run.folders import new_run_folder

    first, second = new_run_folder(tmp_path, "small"), new_run_folder(tmp_path, "small")
    assert first != second and first.is_dir() and second.is_dir()
    assert second.name.startswith(first.name)


def test_a_fault_in_the_loop_still_writes_the_results_and_exits_5(small, tmp_path, capsys, monkeypatch):
    from stack.runtime.mission import Mission

    real_tick = Mission.tick
    calls = {"n": 0}

    def failing_tick(self):
        calls["n"] += 1
        if calls["n"] == 40:
            raise ZeroDivisionError("a bug in the loop")
        real_tick(self)

    monkeypatch.setattr(Mission, "tick", failing_tick)
    out = tmp_path / "run"
    status = main(
        ["run", str(small), "--out", str(out), "--no-progress", "--rerun", "off", "--feedback", "truth"]
    )
    assert status == 5
    printed = capsys.readouterr().out
    assert "the run stopped on an error: ZeroDivisionError: a bug in the loop" in printed
    summary = json.loads((out / "summary.json").read_text())
    assert (summary["ended_by"], summary["complete"]) == ("error", False)
    assert summary["error"] == "ZeroDivisionError: a bug in the loop"
    assert "Traceback" in (out / "error.txt").read_text()
    assert (out / "robot_1.csv").is_file() and (out / "table.png").is_file()


def test_a_run_through_the_webcam_profile_reaches_the_goals_without_contact(small, tmp_path, capsys):
    out = tmp_path / "run"
    argv = ["run", str(small), "--profile", "webcam", "--out", str(out), "--no-progress", "--rerun", "off"]
    assert main(argv) == 0
    assert "small: 2/2 robots reached their goals" in capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text())
    assert summary["fleet"]["all_reached"] and summary["fleet"]["contacts"] == []
    assert summary["profile"] == "webcam"


def test_a_lens_profile_without_the_cameras_height_is_one_line_on_the_twin(small, tmp_path, capsys):
    profile = tmp_path / "lab_camera.toml"
    profile.write_text("[camera]\nfx = 930.0\nfy = 931.0\nk1 = 0.1\n")  # as a lens calibration writes it
    argv = ["run", str(small), "--profile", str(profile), "--out", str(tmp_path / "run"), "--no-progress"]
    assert main([*argv, "--rerun", "off"]) == 2
    err = capsys.readouterr().err
    assert "the twin's camera does not see the whole table: its lower-left corner falls at pixel" in err
    assert "raise camera.height_m" in err
