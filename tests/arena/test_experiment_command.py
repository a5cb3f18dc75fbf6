"""``arena experiment controllers`` writes its table and its findings."""

from __future__ import annotations

import json

from arena.commands.experiment import findings, table


def row(controller, setting, **values):
    base = {
        "controller": controller,
        "setting": setting,
        "reached": True,
        "iterations": 100,
        "time_s": 10.0,
        "max_heading_error_deg": 10.0,
        "ise_heading_deg2s": 100.0,
        "ise_position_mm2s": 10.0,
        "max_position_error_mm": 5.0,
        "total_variation_rpm": 1000.0,
        "max_v_mm_s": 10.0,
        "max_w_rad_s": 1.0,
        "contacts": 0,
    }
    base.update(values)
    return base


def test_findings_say_reproduced_or_not_from_the_numbers():
    rows = [
        row("pid", "4 mm/s", max_heading_error_deg=10.0, ise_heading_deg2s=100.0, time_s=20.0),
        row("pid", "8 mm/s", max_heading_error_deg=20.0, ise_heading_deg2s=100.0, total_variation_rpm=5000.0),
        row("pid", "16 mm/s", max_heading_error_deg=40.0, ise_heading_deg2s=100.0, time_s=5.0),
        row("ik", "k = 3", total_variation_rpm=2000.0, ise_position_mm2s=50.0, max_position_error_mm=4.0),
        row("ik", "k = 5", max_position_error_mm=6.0, max_v_mm_s=20.0),
        row("ik", "k = 7", max_position_error_mm=9.0, max_v_mm_s=30.0, contacts=1),
    ]
    lines = findings(rows)
    assert all("NOT" not in line for line in lines[:6]), lines
    assert lines[-1].endswith("it does too")
    text = table(rows)
    assert text.splitlines()[0].startswith("| controller | setting | reached |")
    assert len(text.splitlines()) == 2 + len(rows)
    json.dumps({"rows": rows, "findings": lines})
