"""``arena experiment controllers``: the reference study's controller comparison, in the twin.

The maze route is driven with the heading PID at 4, 8 and 16 mm/s and with the
inverse-kinematics controller at k = 3, 5 and 7, all from the same planned
route (same seed). The table compares what the reference compared, and a few
lines say which of its findings the twin reproduces.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from stack.runtime.pose_source import FEEDBACKS

SETTINGS = [("pid", 0.004), ("pid", 0.008), ("pid", 0.016), ("ik", 3.0), ("ik", 5.0), ("ik", 7.0)]


def configure(experiment: argparse.ArgumentParser) -> None:
    sub = experiment.add_subparsers(dest="experiment", required=True, metavar="NAME")
    controllers = sub.add_parser(
        "controllers", help="heading PID at 4/8/16 mm/s against IK at k = 3/5/7 on the maze"
    )
    controllers.add_argument("--scenario", default="maze")
    controllers.add_argument("--feedback", choices=FEEDBACKS, default="truth")
    controllers.add_argument("--seed", type=int, default=0)
    controllers.add_argument("--duration", type=float, default=900.0, help="give up after this long [s]")
    controllers.add_argument("--out", type=Path, default=Path("runs/experiment_controllers"))
    controllers.set_defaults(handler=run_controllers)


def run_one(scenario: str, kind: str, value: float, feedback: str, seed: int, duration_s: float) -> dict:
    from arena.twin_mission import twin_mission
    from stack.config import config_from_dict, load_config

    tree = load_config(scenario).model_dump(mode="json")
    tree["control"]["controller"] = kind
    if kind == "pid":
        tree["control"]["linear_speed_m_s"] = value
    else:
        tree["control"]["ik_gain"] = value
    config = config_from_dict(tree, source=f"<{scenario}, {kind} {value}>")
    twin, mission = twin_mission(config, feedback=feedback, seed=seed)
    try:
        mission.survey()
        mission.commands.plan_all()
        mission.commands.start_all()
        report = mission.run(duration_s)
    finally:
        mission.close()
    rid = config.scenario.robots[0].id
    robot = report.robots[rid]
    position_error = mission.records.column(rid, "position_error_m")
    return {
        "controller": kind,
        "setting": f"{value * 1000:.0f} mm/s" if kind == "pid" else f"k = {value:g}",
        "reached": robot.reached,
        "iterations": robot.iterations,
        "time_s": robot.time_to_goal_s,
        "max_heading_error_deg": robot.max_heading_error_deg,
        "ise_heading_deg2s": robot.ise_heading_rad2s * math.degrees(1) ** 2,
        "ise_position_mm2s": robot.ise_position_m2s * 1e6,
        "max_position_error_mm": float(position_error.max() * 1e3),
        "total_variation_rpm": robot.total_variation_rpm,
        "max_w_rad_s": robot.max_w_rad_s,
        "max_v_mm_s": robot.max_v_m_s * 1e3,
        "contacts": len(twin.world.contacts),
    }


def findings(rows: list[dict]) -> list[str]:
    pid = [r for r in rows if r["controller"] == "pid"]
    ik = [r for r in rows if r["controller"] == "ik"]
    pid8 = next(r for r in pid if r["setting"] == "8 mm/s")
    lines = []

    def verdict(ok: bool) -> str:
        return "reproduced" if ok else "NOT reproduced"

    errors = [r["max_heading_error_deg"] for r in pid]
    per_second = [r["ise_heading_deg2s"] / max(r["time_s"] or 1.0, 1e-9) for r in pid]
    listed = ", ".join(f"{e:.1f}" for e in errors)
    lines.append(
        f"faster PID gives larger heading errors ({listed} deg at 4/8/16 mm/s): "
        + verdict(errors[2] > errors[0])
    )
    lines.append(
        f"faster PID gives a larger heading ISE per second driven "
        f"({', '.join(f'{p:.1f}' for p in per_second)} deg^2): " + verdict(per_second[2] > per_second[0])
    )
    ik3 = next(r for r in ik if r["setting"] == "k = 3")
    lines.append(
        f"IK has a lower total variation of the wheel commands than the PID at 8 mm/s "
        f"({ik3['total_variation_rpm']:.0f} against {pid8['total_variation_rpm']:.0f} RPM): "
        + verdict(ik3["total_variation_rpm"] < pid8["total_variation_rpm"])
    )
    lines.append(
        f"IK has a higher position ISE than the PID at 8 mm/s "
        f"({ik3['ise_position_mm2s']:.0f} against {pid8['ise_position_mm2s']:.0f} mm^2 s): "
        + verdict(ik3["ise_position_mm2s"] > pid8["ise_position_mm2s"])
    )
    widest = [r["max_position_error_mm"] for r in ik]
    listed = ", ".join(f"{w:.1f}" for w in widest)
    lines.append(
        f"a higher IK gain makes wider curves (largest position error {listed} mm at k = 3/5/7): "
        + verdict(widest[2] > widest[0])
    )
    speeds = [r["max_v_mm_s"] for r in ik]
    lines.append(
        f"a higher IK gain drives faster (peak {', '.join(f'{v:.0f}' for v in speeds)} mm/s): "
        + verdict(speeds[2] > speeds[0])
    )
    contacts = [r for r in ik if r["contacts"]]
    lines.append(
        "at k = 7 the reference's robot clipped an obstacle; here "
        + (
            "it does too"
            if any(r["setting"] == "k = 7" for r in contacts)
            else "no contact happens (the twin does not reproduce it)"
        )
    )
    return lines


COLUMNS = [
    ("controller", "controller", "{}"),
    ("setting", "setting", "{}"),
    ("reached", "reached", "{}"),
    ("iterations", "iterations", "{}"),
    ("time [s]", "time_s", "{:.1f}"),
    ("max heading error [deg]", "max_heading_error_deg", "{:.1f}"),
    ("ISE heading [deg^2 s]", "ise_heading_deg2s", "{:.0f}"),
    ("ISE position [mm^2 s]", "ise_position_mm2s", "{:.0f}"),
    ("max position error [mm]", "max_position_error_mm", "{:.1f}"),
    ("total variation [RPM]", "total_variation_rpm", "{:.0f}"),
    ("peak v [mm/s]", "max_v_mm_s", "{:.1f}"),
    ("peak w [rad/s]", "max_w_rad_s", "{:.2f}"),
    ("contacts", "contacts", "{}"),
]


def table(rows: list[dict]) -> str:
    lines = ["| " + " | ".join(title for title, _, _ in COLUMNS) + " |", "|" + " --- |" * len(COLUMNS)]
    for row in rows:
        cells = []
        for _, key, fmt in COLUMNS:
            value = row[key]
            if key == "reached":
                value = "yes" if value else "no"
            cells.append("-" if value is None else fmt.format(value))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def run_controllers(args: argparse.Namespace) -> int:
    rows = []
    for kind, value in SETTINGS:
        rows.append(run_one(args.scenario, kind, value, args.feedback, args.seed, args.duration))
        outcome = "reached" if rows[-1]["reached"] else "did not reach"
        print(f"  {kind} {rows[-1]['setting']}: {outcome} the goal")
    text = table(rows)
    lines = findings(rows)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "controllers.json").write_text(
        json.dumps({"rows": rows, "findings": lines}, indent=2, default=_plain)
    )
    (args.out / "controllers.md").write_text(text + "\n\n" + "\n".join(f"- {line}" for line in lines) + "\n")
    print(text)
    print()
    for line in lines:
        print(f"- {line}")
    return 0 if all(r["reached"] for r in rows) else 1


def _plain(value):
    import numpy as np

    if isinstance(value, np.floating | np.integer):
        return value.item()
    raise TypeError(type(value).__name__)
