"""A stage of the tick: each robot's target. A running robot's moves past the waypoints it
has reached, and its arrival at the last finishes it; a robot that is done keeps its place,
and drives back to its goal when pushed off it (making way for another)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from stack.runtime.events import RobotFinished
from stack.runtime.fleet import RobotState

if TYPE_CHECKING:
    from stack.control.route import RouteProgress
    from stack.runtime.parts import MissionParts


class Targets:
    def __init__(self, parts: MissionParts) -> None:
        self._parts = parts
        self.returning = np.zeros(len(parts.ids), bool)
        """Robots at their goal once, since pushed off it, driving back to it (in the fleet's
        order)."""

    def advance(self, now: float) -> tuple[np.ndarray, np.ndarray]:
        """Move every running robot's target past reached waypoints; finish arrivals.
        Returns the control points and the targets (a robot with none targets itself)."""
        parts = self._parts
        controller, replanner, fleet = parts.controller, parts.replanner, parts.fleet
        point = controller.control_point(parts.poses.poses)
        if replanner.rejoins:
            caught = replanner.catch_up(point)
            if caught:
                controller.reset(np.array(caught))
        targets = point.copy()
        for k, rid in enumerate(parts.ids):
            slot = fleet.slots[rid]
            if slot.state == RobotState.DONE and slot.progress is not None:
                targets[k] = self._keep_station(k, slot.progress, point[k])
                continue
            self.returning[k] = False
            if slot.state != RobotState.RUNNING or slot.progress is None:
                continue
            if slot.progress.advance(point[k]):
                controller.reset(np.array([k]))
            if slot.progress.on_last and slot.progress.arrived(point[k]):
                slot.finished_s = parts.clock.since_start(now)
                fleet.move(rid, RobotState.DONE, now)
                parts.safety.release(rid, now)
                parts.bus.publish(RobotFinished(now, rid, True))
            targets[k] = slot.progress.target
        return point, targets

    def _keep_station(self, k: int, progress: RouteProgress, point: np.ndarray) -> np.ndarray:
        """The target of robot ``k``, done: its goal while it drives back there, having been
        pushed past twice the goal's tolerance off it; else where it is (it stands)."""
        off = progress.from_goal_m(point)
        if self.returning[k] and off <= progress.goal_tolerance_m:
            self.returning[k] = False
        elif not self.returning[k] and off > 2 * progress.goal_tolerance_m:
            self.returning[k] = True
            self._parts.controller.reset(np.array([k]))
        return progress.goal if self.returning[k] else point
