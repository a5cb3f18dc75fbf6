"""A run replayed closed loop on the twin (``arena twin replay --closed-loop``): the run's
scenario, controller, safety filter, feedback and seed, opened on the twin as every run is
(:func:`run.opening.open_run`), the twin driving itself; each robot's figures beside the
run's."""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from stack.config.schema import ArenaConfig

CLOSED_LOOP_FIGURES = (
    "time_to_goal_s",
    "driven_length_m",
    "ise_position_m2s",
    "ise_heading_rad2s",
    "total_variation_rpm",
    "max_heading_error_deg",
)
"""Each robot's figures of a closed-loop replay, the run's beside the twin's (the report's
names, ``stack.runtime.report.RobotReport``)."""


class NotTheTwins(ValueError):
    """The run's controller or safety filter is not one the twin has."""


def replay_closed_loop(config: ArenaConfig, summary: dict) -> dict:
    """The run of ``summary`` (its ``summary.json``) on the twin of ``config``: each robot's
    :data:`CLOSED_LOOP_FIGURES`, the run's beside the twin's, and the replay's end and time."""
    from run.opening import open_run
    from run.spec import RunSpec
    from stack.registry import UnknownEntry

    spec = RunSpec(
        config=config,
        controller=summary.get("controller"),
        safety=summary.get("safety_filter"),
        seed=summary["seed"],
        feedback=summary.get("feedback") or "camera",
        planner_workers=1,
    )
    duration_s = max(60.0, 3.0 * float(summary.get("duration_s") or 0.0))
    wall = time.perf_counter()
    try:
        with open_run(spec) as run:
            result = run.drive(duration_s, interrupts="raise")
    except UnknownEntry as exc:
        raise NotTheTwins(f"the run's controller or safety filter is not the twin's: {exc}") from None
    result.raise_fault()
    robots = {}
    for rid, logged in sorted(summary.get("robots", {}).items()):
        twin = result.report.robots.get(int(rid))
        mine = {} if twin is None else twin.as_json()
        robots[rid] = {
            name: {"run": _rounded(logged.get(name)), "twin": _rounded(mine.get(name))}
            for name in CLOSED_LOOP_FIGURES
        }
    return {
        "ended_by": result.ended_by,
        "sim_s": round(result.sim_s, 3),
        "wall_s": round(time.perf_counter() - wall, 3),
        "robots": robots,
    }


def _rounded(value: object) -> object:
    return round(value, 4) if isinstance(value, float) else value
