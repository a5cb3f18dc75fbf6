"""A mission cell: the scenario on the twin, surveyed, planned and driven until every robot
is at its goal or the cell's duration runs out.

One row per cell, for the whole fleet: a one-robot scenario (the reference's
studies) gives that robot's figures; with more robots, the largest error and
the latest arrival count, and the ISE and total variation are the robots'
mean.
"""

from __future__ import annotations

import math
from typing import Any

from arena.sweep.cells.base import CellInput, CellKind, Figure

FIGURES = (
    Figure("reached", bool, "every robot given a goal reached it"),
    Figure("robots_reached", int, "how many robots reached their goals"),
    Figure("time_s", float, "simulated time until the last robot reached its goal [s]"),
    Figure("iterations", int, "control iterations of the robot that took longest"),
    Figure("max_heading_error_deg", float, "largest heading error [deg]"),
    Figure(
        "max_route_turn_deg",
        float,
        "the planned route's sharpest turn, from the start heading on: what a robot that re-aims at "
        "every waypoint has as its heading error there [deg]",
    ),
    Figure("ise_heading_deg2s", float, "ISE of the heading error [deg^2 s]"),
    Figure("ise_position_mm2s", float, "ISE of the position error [mm^2 s]"),
    Figure("max_position_error_mm", float, "largest distance from the route [mm]"),
    Figure("total_variation_rpm", float, "total variation of the wheel commands [RPM]"),
    Figure("max_v_mm_s", float, "peak linear speed [mm/s]"),
    Figure("max_w_rad_s", float, "peak turn rate [rad/s]"),
    Figure("contacts", int, "contacts the twin's physics recorded (ground truth)"),
    Figure("monitor_stops", int, "holds the safety filter put on robots"),
    Figure("replans", int, "routes replanned round other robots"),
    Figure("sim_duration_s", float, "simulated time the cell ran [s]"),
)


def prepare() -> None:
    import run.opening  # noqa: F401  (the runs layer, once per process)
    import twin.backend  # noqa: F401  (the twin, physics and perception)
    from stack.planning.planner import load_compiled

    load_compiled()


def run(cell: CellInput) -> dict[str, Any]:
    from run.opening import open_run
    from run.spec import RunSpec

    config = cell.config
    goals = [r.id for r in config.scenario.robots if r.goal_xy_m is not None]
    if not goals:
        raise ValueError(f"scenario {config.scenario.name!r} has no robot with a goal to drive to")
    spec = RunSpec(config=config, feedback=cell.feedback, seed=cell.seed, planner_workers=1)
    with open_run(spec) as opened:
        result = opened.drive(cell.duration_s, interrupts="raise")
        result.raise_fault()
    done, report = result.snapshot, result.report
    robots = [report.robots[rid] for rid in goals]
    position_error = max(
        float(done.records.column(rid, "position_error_m").max(initial=0.0)) for rid in goals
    )
    reached = all(r.reached for r in robots)
    turns = [_sharpest_turn_deg(done, rid) for rid in goals]

    def mean(values: list[float]) -> float:
        return sum(values) / len(values)

    return {
        "reached": reached,
        "robots_reached": sum(r.reached for r in robots),
        "time_s": max(r.time_to_goal_s or 0.0 for r in robots) if reached else None,
        "iterations": max(r.iterations for r in robots),
        "max_heading_error_deg": max(r.max_heading_error_deg for r in robots),
        "max_route_turn_deg": max(turns),
        "ise_heading_deg2s": mean([r.ise_heading_rad2s * math.degrees(1) ** 2 for r in robots]),
        "ise_position_mm2s": mean([r.ise_position_m2s * 1e6 for r in robots]),
        "max_position_error_mm": position_error * 1e3,
        "total_variation_rpm": mean([r.total_variation_rpm for r in robots]),
        "max_v_mm_s": max(r.max_v_m_s for r in robots) * 1e3,
        "max_w_rad_s": max(r.max_w_rad_s for r in robots),
        "contacts": len(result.contacts or []),
        "monitor_stops": sum(r.monitor_stops for r in robots),
        "replans": sum(r.replans for r in robots),
        "sim_duration_s": report.duration_s,
    }


def _sharpest_turn_deg(done: Any, robot_id: int) -> float:
    import numpy as np

    plan = done.slots[robot_id].first_plan
    start = next(r for r in done.config.scenario.robots if r.id == robot_id)
    if plan is None:
        return 0.0
    steps = np.diff(plan.route, axis=0)
    bearings = np.r_[math.radians(start.start_heading_deg), np.arctan2(steps[:, 1], steps[:, 0])]
    turns = np.abs((np.diff(bearings) + math.pi) % (2 * math.pi) - math.pi)
    return float(np.degrees(turns.max())) if len(turns) else 0.0


MISSION = CellKind("mission", FIGURES, run, prepare)
