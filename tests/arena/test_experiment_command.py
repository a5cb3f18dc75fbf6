"""``arena experiment controllers`` is the controllers sweep on one seed: its report and exit
status."""

from __future__ import annotations

import pyarrow.parquet as pq

from arena.cli import main
from stack.config import CONFIG_DIR

SHORT = f"""
include = "{(CONFIG_DIR / "arena.toml").as_posix()}"

[scenario]
name = "short"

[[scenario.robots]]
id = 1
start_xy_m = [0.20, 0.25]
start_heading_deg = 0.0
goal_xy_m = [0.30, 0.31]
"""
"""One robot, a route of 12 cm with a turn in it: the PID at 4 mm/s home in half a minute
simulated (the study's maze route takes it some ten minutes)."""


def test_the_controller_study_runs_six_settings_and_judges_the_findings(tmp_path, capsys):
    scenario = tmp_path / "short.toml"
    scenario.write_text(SHORT)
    out = tmp_path / "study"
    status = main(
        ["experiment", "controllers", "--scenario", str(scenario), "--out", str(out), "--workers", "2"]
    )
    printed = capsys.readouterr().out
    rows = pq.read_table(out / "results.parquet").to_pylist()
    assert [
        (r["control.controller"], r["control.pid.linear_speed_m_s"], r["control.ik.gain"]) for r in rows
    ] == [
        ("pid", 0.004, 3.0),
        ("pid", 0.008, 3.0),
        ("pid", 0.016, 3.0),
        ("ik", 0.008, 3.0),
        ("ik", 0.008, 5.0),
        ("ik", 0.008, 7.0),
    ]
    assert status == (0 if all(r["reached"] for r in rows) else 1)
    pid = [r["time_s"] for r in rows[:3]]
    assert pid[0] > pid[1] > pid[2], "at constant speed, twice as fast is about half the time"
    assert printed.startswith("# Sweep `controllers`")
    assert printed.count("- **") == 7, "every finding of the spec gets a verdict"


def test_on_the_reference_profile_the_json_has_the_rows_and_every_finding(tmp_path, capsys):
    import json

    scenario = tmp_path / "short.toml"
    scenario.write_text(SHORT)
    out = tmp_path / "study"
    args = ["experiment", "controllers", "--scenario", str(scenario), "--out", str(out), "--workers", "2"]
    main([*args, "--profile", "reference_table", "--json"])
    printed = json.loads(capsys.readouterr().out)
    rows = printed["rows"]
    assert [(r["controller"], r.get("speed_m_s"), r.get("gain")) for r in rows] == [
        ("pid", 0.004, None),
        ("pid", 0.008, None),
        ("pid", 0.016, None),
        ("ik", None, 3.0),
        ("ik", None, 5.0),
        ("ik", None, 7.0),
    ]
    assert all(r["profile"] == "reference_table" and r["seeds"] == 1 for r in rows)
    for key in ("max_heading_error_deg", "ise_heading", "ise_position", "total_variation_rpm", "time_s"):
        assert all(isinstance(r[key], float) for r in rows), key
    assert len(printed["findings"]) == 7
    assert {f["reproduced"] for f in printed["findings"]} <= {True, False, None}
    assert all(f["finding"] and f["evidence"] for f in printed["findings"])
    table = pq.read_table(out / "results.parquet").to_pylist()
    assert {r["profile"] for r in table} == {"reference_table"}
