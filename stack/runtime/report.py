"""The figures of a run, the same for ``arena run``, ``arena experiment`` and the environments.

:func:`tracking_figures` computes the reference's figures of one robot's run
(ISE of position and heading error, total variation of the wheel commands,
largest heading error, driven length) from its time series; the mission's
report adds what the mission knows (reached, routes, holds, replans).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from stack.metrics.run_metrics import ise, path_length, total_variation
from stack.runtime.fleet import RobotSlot, RobotState
from stack.runtime.records import RunRecords
from stack.safety.holds import Hold


@dataclass(frozen=True, kw_only=True)
class TrackingFigures:
    driven_length_m: float
    ise_position_m2s: float
    ise_heading_rad2s: float
    total_variation_rpm: float
    max_heading_error_deg: float
    max_w_rad_s: float
    max_v_m_s: float
    iterations: int


def tracking_figures(
    t_s: np.ndarray,
    xy_m: np.ndarray,
    position_error_m: np.ndarray,
    heading_error_rad: np.ndarray,
    wheels_rpm: np.ndarray,
    v_m_s: np.ndarray,
    w_rad_s: np.ndarray,
) -> TrackingFigures:
    """The figures of one robot from its (T,) series, (T, 2) positions and (T, 2) wheel speeds."""
    some = len(t_s) > 0
    return TrackingFigures(
        driven_length_m=round(path_length(xy_m), 4),
        ise_position_m2s=ise(position_error_m, t_s),
        ise_heading_rad2s=ise(heading_error_rad, t_s),
        total_variation_rpm=total_variation(wheels_rpm),
        max_heading_error_deg=float(np.degrees(np.abs(heading_error_rad).max())) if some else 0.0,
        max_w_rad_s=float(np.abs(w_rad_s).max()) if some else 0.0,
        max_v_m_s=float(np.abs(v_m_s).max()) if some else 0.0,
        iterations=len(t_s),
    )


@dataclass(frozen=True, kw_only=True)
class RobotReport(TrackingFigures):
    reached: bool
    state: str
    reason: str
    time_to_goal_s: float | None
    planned_length_m: float | None
    final_route_length_m: float | None
    monitor_stops: int
    replans: int

    def as_json(self) -> dict:
        return asdict(self)


@dataclass(frozen=True, kw_only=True)
class MissionReport:
    duration_s: float
    wall_s: float
    iterations: int
    robots: dict[int, RobotReport]
    holds: list[dict]
    crossings: list[dict]
    real_time_factor: float = field(default=math.inf)
    timing: dict = field(default_factory=dict)
    """The loop's timing as it ran (:class:`~stack.runtime.timing_log.TimingLog`), whether poses
    were predicted, and the config's timing."""
    lost: dict | None = None
    """The camera or coordinator whose loss ended the run: what, when [s into the run], why."""
    stops: dict[int, dict] = field(default_factory=dict)
    """Robot id -> how its stop at the end went: confirmed, attempts, last delivery status."""


def robot_report(records: RunRecords, slot: RobotSlot, holds: list[Hold]) -> RobotReport:
    """One robot's figures up to its arrival (or the end of the run)."""
    robot_id = slot.robot_id
    r = records
    t = r.column(robot_id, "t_s")
    until = slice(None) if slot.finished_s is None else t <= slot.finished_s + 1e-9
    figures = tracking_figures(
        t[until],
        np.column_stack([r.column(robot_id, "x_m"), r.column(robot_id, "y_m")])[until],
        r.column(robot_id, "position_error_m")[until],
        r.column(robot_id, "heading_error_rad")[until],
        np.column_stack([r.column(robot_id, "left_rpm"), r.column(robot_id, "right_rpm")])[until],
        r.column(robot_id, "v_m_s")[until],
        r.column(robot_id, "w_rad_s")[until],
    )
    return RobotReport(
        **asdict(figures),
        reached=slot.state == RobotState.DONE,
        state=slot.state.value,
        reason=slot.reason,
        time_to_goal_s=slot.finished_s,
        planned_length_m=None if slot.first_plan is None else round(slot.first_plan.cost, 4),
        final_route_length_m=None if slot.plan is None else round(slot.plan.cost, 4),
        monitor_stops=sum(1 for h in holds if h.robot_id == robot_id),
        replans=slot.replans,
    )
