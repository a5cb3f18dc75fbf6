"""A stage of the tick: its record, one :class:`~stack.runtime.records.TickRow` per robot."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from stack.runtime.records import TickRow

if TYPE_CHECKING:
    from stack.runtime.actuation import WheelStep
    from stack.runtime.parts import MissionParts


def record_tick(
    parts: MissionParts,
    now: float,
    point: np.ndarray,
    targets: np.ndarray,
    heading_error: np.ndarray,
    running: np.ndarray,
    step: WheelStep,
) -> dict[int, TickRow]:
    """Add this tick's rows to the mission's records; returns them by robot id."""
    poses_now = parts.poses
    # Python floats for the rows, in one conversion per array
    poses = poses_now.poses.tolist()
    unwrapped = poses_now.unwrapped.tolist()
    bearing = (poses_now.poses[:, 2] + heading_error).tolist()
    error = np.where(running, heading_error, 0.0).tolist()
    target, vs, ws, lefts, rights = (
        targets.tolist(),
        step.v_m_s.tolist(),
        step.w_rad_s.tolist(),
        step.left_rpm.tolist(),
        step.right_rpm.tolist(),
    )
    t = parts.clock.since_start(now)
    fleet, holds, records = parts.fleet, step.holds, parts.records
    rows = {}
    for k, rid in enumerate(parts.ids):
        slot = fleet.slots[rid]
        held = holds.get(rid)
        (x, y, heading), (tx, ty) = poses[k], target[k]
        row = TickRow(
            t,
            x,
            y,
            heading,
            unwrapped[k],
            tx,
            ty,
            bearing[k],
            error[k],
            slot.progress.cross_track_m(point[k]) if slot.progress is not None else 0.0,
            vs[k],
            ws[k],
            lefts[k],
            rights[k],
            fleet.shown(rid, holds),
            held.reason.name.lower() if held else "",
        )
        records.add(rid, row)
        rows[rid] = row
    return rows
