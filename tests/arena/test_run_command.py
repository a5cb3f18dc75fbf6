"""A full seeded ``arena run`` on camera feedback, short; and its failure exit status."""

from __future__ import annotations

import csv
import json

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
        "/robots/1/heading_error_deg",
    } <= entities
    # the series go in as columns a second at a time, and every tick's sample is there
    samples = sum(c.num_rows for c in chunks if str(c.entity_path) == "/robots/1/left_rpm")
    assert samples == len(rows)


def test_time_running_out_fails_the_run_with_a_non_zero_status(small, tmp_path, capsys):
    out = tmp_path / "short"
    assert (
        main(["run", str(small), "--out", str(out), "--duration", "2", "--no-progress", "--rerun", "off"])
        == 1
    )
    summary = json.loads((out / "summary.json").read_text())
    assert summary["robots"]["1"]["state"] == "failed"
    assert "time ran out" in summary["robots"]["1"]["reason"]


def test_a_survey_that_cannot_see_the_table_is_one_line_and_exit_status_2(small, tmp_path, capsys):
    """The camera looks at the floor beside the table: no reference marker, no calibration."""
    away = tmp_path / "away.toml"
    away.write_text(f'include = "{small.as_posix()}"\n[camera]\ncenter_xy_m = [3.0, 3.0]\n')
    out = tmp_path / "away"
    assert main(["run", str(away), "--out", str(out), "--no-progress", "--rerun", "off"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        "arena: error: survey failed after 90 frames: the table is not calibrated "
        "(fewer than two reference markers seen)"
    ]
