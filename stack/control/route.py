"""Each robot's route and how far along it the robot is."""

from __future__ import annotations

import math

import numpy as np


class RouteProgress:
    """Waypoint bookkeeping for one robot: the current target, reached or not."""

    def __init__(self, route_m: np.ndarray, waypoint_radius_m: float, goal_tolerance_m: float) -> None:
        self.route = np.asarray(route_m, dtype=float)
        self._points = [(float(x), float(y)) for x, y in self.route]
        """The route as floats: the per-tick bookkeeping below stays in plain Python, cheaply."""
        self.index = 1 if len(self.route) > 1 else 0
        self.waypoint_radius_m = waypoint_radius_m
        self.goal_tolerance_m = goal_tolerance_m

    @property
    def target(self) -> np.ndarray:
        return self.route[self.index]

    @property
    def goal(self) -> np.ndarray:
        return self.route[-1]

    @property
    def on_last(self) -> bool:
        return self.index == len(self.route) - 1

    def advance(self, point: np.ndarray) -> bool:
        """Move past reached waypoints; returns True when a new target was taken."""
        moved = False
        x, y = float(point[0]), float(point[1])
        while not self.on_last:
            tx, ty = self._points[self.index]
            if math.hypot(tx - x, ty - y) > self.waypoint_radius_m:
                break
            self.index += 1
            moved = True
        return moved

    @property
    def target_and_next(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """The target and the waypoint after it, as floats (not on the last)."""
        return self._points[self.index], self._points[self.index + 1]

    def take_next(self) -> None:
        """Make the next waypoint the target (a robot pushed past its target; not on the last)."""
        self.index += 1

    def arrived(self, point: np.ndarray) -> bool:
        return self.from_goal_m(point) <= self.goal_tolerance_m

    def from_goal_m(self, point: np.ndarray) -> float:
        gx, gy = self._points[-1]
        return math.hypot(gx - float(point[0]), gy - float(point[1]))

    def cross_track_m(self, point: np.ndarray) -> float:
        """Distance from the point to the route near where the robot is (the position error):
        the segment being followed and the two before it, so that taking the next
        waypoint a little early does not count as an error."""
        px, py = float(point[0]), float(point[1])
        best = math.inf
        for k in range(max(self.index - 2, 0), self.index):
            ax, ay = self._points[k]
            bx, by = self._points[k + 1]
            dx, dy = bx - ax, by - ay
            dd = dx * dx + dy * dy
            t = 0.0 if dd == 0.0 else min(max(((px - ax) * dx + (py - ay) * dy) / dd, 0.0), 1.0)
            best = min(best, math.hypot(ax + t * dx - px, ay + t * dy - py))
        if best == math.inf:
            best = math.hypot(self._points[0][0] - px, self._points[0][1] - py)
        return best
