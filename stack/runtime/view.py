"""What the mission is doing now, as one typed, read-only value: the robots' poses, states and
holds, the last (v, w) each was sent, batteries, the radio's delivery, the lost device.

Taken on the loop's thread between ticks (``Mission.view``, :mod:`stack.runtime.mission`),
cheap enough for every state message a page gets; its readers (the console, a lab's
dashboard) never reach into the mission's parts. For what the mission has done so far (the
rows, the holds, the report) see :mod:`stack.runtime.snapshot`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from stack.messages import BatteryReading
    from stack.runtime.events import DeviceLost
    from stack.runtime.parts import MissionParts
    from stack.safety.holds import Hold

SEEN_WITHIN_S = 0.5
"""A robot counts as seen when its last pose is at most this old [s]."""


@dataclass(frozen=True, slots=True)
class RobotView:
    id: int
    state: str
    """As the operator sees it ("held" for a running robot the safety filter stops)."""
    reason: str
    """Why it failed, or ""."""
    hold: Hold | None
    pose: tuple[float, float, float]
    """x [m], y [m], heading [rad]."""
    seen: bool
    v_m_s: float
    w_rad_s: float
    """The (v, w) it was last sent."""
    goal_m: tuple[float, float] | None
    battery: BatteryReading | None
    delivery: float | None
    """The fraction of its radio frames delivered so far."""
    replans: int


@dataclass(frozen=True, slots=True)
class MissionView:
    t_s: float
    """Time since the mission started [s]."""
    iteration: int
    robots: tuple[RobotView, ...]
    lost: DeviceLost | None
    frame_age_s: float | None
    """Since the newest camera frame [s]; None before the first."""


def view_of(parts: MissionParts) -> MissionView:
    """The view of a mission made of ``parts``, now."""
    now = parts.clock.now()
    holds = parts.safety.open
    delivery = parts.backend.radio.delivery_rates()
    fleet, known = parts.fleet, parts.poses
    poses = known.poses.tolist()
    robots = []
    for k, rid in enumerate(parts.ids):
        slot = fleet.slots[rid]
        rows = parts.records.rows(rid)
        last = rows[-1] if rows else None
        x, y, heading = poses[k]
        robots.append(
            RobotView(
                id=rid,
                state=fleet.shown(rid, holds),
                reason=slot.reason,
                hold=holds.get(rid),
                pose=(x, y, heading),
                seen=bool(now - known.last_seen_s[k] <= SEEN_WITHIN_S),
                v_m_s=last.v_m_s if last else 0.0,
                w_rad_s=last.w_rad_s if last else 0.0,
                goal_m=None if slot.goal_m is None else (float(slot.goal_m[0]), float(slot.goal_m[1])),
                battery=parts.batteries.get(rid),
                delivery=delivery.get(rid),
                replans=slot.replans,
            )
        )
    last_frame = known.last_frame_s
    return MissionView(
        t_s=parts.clock.since_start(now),
        iteration=parts.iterations,
        robots=tuple(robots),
        lost=parts.commands.lost,
        frame_age_s=now - last_frame if math.isfinite(last_frame) else None,
    )
