"""Routes round the robots that hold a robot up, when the safety filter says it is due.

The holders become discs that keep the new route outside the gap rule's lane
round them: two body radii plus a clearance, less the guard band the planner
adds itself, shrunk where the robot already stands closer (the gap rule
still keeps bodies apart). A detour needs a smaller tree than a route across
the table. A robot whose attempt finds no way round waits ``REPLAN_RETRY_S``
before the next, and meanwhile does not hold back the others of its knot.

A filter that bends commands (barriers) may push a robot off its route: made
way for another, circled out of a deadlock. From where it is, the way to its
next waypoint may then cut an obstacle's guard band, and the barrier holds it
against the obstacle for good (four_robots lost two robots to it). A robot
whose way to its target has crossed the guard band for ``REJOIN_AFTER_S`` gets
a route to its goal from where it stands (stepping out of the guard band first
where it is in it): :meth:`Replanner.rejoin`. And a robot pushed past its target
(circled round a crowd with it, nearer the next waypoint now) takes the next one
where its way there is free: :meth:`Replanner.catch_up`. The inverse-kinematics
controller's 2 cm sub-segments put targets in the middle of the swap's crowd, which
circled its robots round them for good: 0 of 16 home in 240 s, and 16 with it.

A robot that stands inside a holder's lane already (nearer than the gap rule
lets it pass) would get a route that grazes the holder from where it stands,
and the gap rule would hold it on it again, replan after replan (the soak
found two robots at it for minutes). It first steps straight back from the
holder to where a full-width pass begins, then goes round.
"""

from __future__ import annotations

import dataclasses
import logging

import numpy as np

from stack.config.schema import ArenaConfig
from stack.control.route import RouteProgress
from stack.occupancy import OccupancyMap, guard_band_m, robot_radius_m
from stack.planning.collision import jump_grid, point_free, segment_free, segments_free
from stack.planning.planner import plan_route
from stack.planning.result import PlanningError, PlanResult
from stack.runtime.fleet import Fleet, RobotState
from stack.runtime.poses import FleetPoses
from stack.runtime.routes import Routes
from stack.safety.base import SafetyFilter

log = logging.getLogger(__name__)

REPLAN_NODES = 400
REPLAN_RETRY_S = 1.0
"""After a replanning attempt finds no way round, wait this long before the next [s]."""
REJOIN_AFTER_S = 1.0
"""A robot whose way to its target has crossed the guard band this long is re-routed [s]."""
REJOIN_BACKOFF = 5
"""Re-routes that leave the way blocked double the wait before the next, this many times at
most (1 s to 32 s): a robot its controller cannot bring onto any route is not replanned
every second."""
STEP_OUT_M = (0.01, 0.02, 0.03, 0.05)
"""How far a robot in the guard band looks for a free point to start its new route from [m]."""


class Replanner:
    def __init__(
        self,
        config: ArenaConfig,
        fleet: Fleet,
        poses: FleetPoses,
        routes: Routes,
        safety: SafetyFilter,
        *,
        seed: int = 0,
        follows_routes: bool = True,
    ) -> None:
        """``follows_routes``: False for a controller that finds its own way (a lab program's
        pilot): there is no route to rejoin."""
        self.config = config
        self.fleet, self.poses, self.routes, self.safety = fleet, poses, routes, safety
        self.seed = seed
        guard = guard_band_m(config)
        self.guard_m = guard
        self.disc_radius_m = 2 * robot_radius_m(config) + config.safety.pass_clearance_m - guard
        self.pass_from_m = 2 * robot_radius_m(config) + safety.min_gap_m + config.safety.pass_clearance_m
        """How far from a holder a pass round it at full width can begin [m]."""
        self.params = config.planner.model_copy(update={"nodes": min(config.planner.nodes, REPLAN_NODES)})
        self.rejoins = safety.displaces and follows_routes
        """Whether robots pushed off their way are re-routed (:meth:`rejoin`): where the filter
        moves robots, and the controller follows routes (a lab program finds its own way)."""
        n = len(fleet.ids)
        self._blocked_since = np.full(n, np.nan)
        """Since when each robot's way to its target has been blocked (NaN: it is not) [s]."""
        self._rejoined = np.zeros(n, int)
        """Re-routes of each robot since its way was last clear."""

    def step(self, now_s: float) -> None:
        """Replan every robot the filter reports due, and tell the filter which got a route."""
        slots = self.fleet.slots
        cooling = {rid for rid, slot in slots.items() if now_s < slot.next_replan_s}
        poses = self.poses.poses
        for rid, holders in self.safety.due_for_replan(now_s, cooling):
            slot = slots[rid]
            if slot.state != RobotState.RUNNING or slot.goal_m is None:
                continue
            slot.next_replan_s = now_s + REPLAN_RETRY_S
            here = poses[self.fleet.index[rid], :2]
            centres = [poses[self.fleet.index[h], :2] for h in holders]
            occupancy = self.routes.map_with(self._discs(here, centres))
            start = self._step_back(here, centres, occupancy)
            if start is not here:
                occupancy = self.routes.map_with(self._discs(start, centres))
            result = self._route_from(rid, here, start, occupancy, slot.goal_m, slot.replans)
            if result is None:
                continue
            self.routes.install(rid, result, now_s, replanned=True)
            self.safety.replanned(rid, now_s)
            log.info("robot %d replanned around %s", rid, list(holders))

    def rejoin(self, now_s: float, targets: np.ndarray, running: np.ndarray) -> None:
        """A route from where it stands for every running robot (``running``, in the fleet's
        order) whose straight way to its target (``targets``, (N, 2), the tick's) has crossed
        the guard band for ``REJOIN_AFTER_S``: at most one attempt a ``REPLAN_RETRY_S``,
        doubled after each re-route that left the way blocked. The ways are checked in one
        compiled call: every tick, for every robot."""
        occupancy = self.routes.occupancy
        if occupancy is None:
            return
        grid, res = jump_grid(occupancy), occupancy.resolution_m
        here = np.ascontiguousarray(self.poses.poses[:, :2], dtype=np.float64)
        free = segments_free(here, np.ascontiguousarray(targets, dtype=np.float64), grid, res)
        blocked = running & ~free
        self._blocked_since[~blocked] = np.nan
        self._rejoined[running & free] = 0
        self._blocked_since[blocked & np.isnan(self._blocked_since)] = now_s
        for k in np.flatnonzero(blocked & (now_s - self._blocked_since >= REJOIN_AFTER_S)):
            rid = self.fleet.ids[k]
            slot = self.fleet.slots[rid]
            if slot.progress is None or slot.goal_m is None or now_s < slot.next_replan_s:
                continue
            tries = int(self._rejoined[k])
            slot.next_replan_s = now_s + REPLAN_RETRY_S * 2 ** min(tries, REJOIN_BACKOFF)
            point = here[k].copy()
            x, y = float(point[0]), float(point[1])
            start = point if point_free(x, y, grid, res) else self._step_out(point, grid, res)
            if start is None:
                continue
            result = self._route_from(rid, point, start, occupancy, slot.goal_m, slot.replans)
            if result is None:
                continue
            self.routes.install(rid, result, now_s, replanned=True)
            self._blocked_since[k] = np.nan
            self._rejoined[k] = tries + 1
            tx, ty = targets[k]
            log.info(
                "robot %d was off its way to (%.3f, %.3f): re-routed from (%.3f, %.3f)", rid, tx, ty, x, y
            )

    def catch_up(self, points: np.ndarray) -> list[int]:
        """Running robots (fleet indices) whose control point (``points``, (N, 2)) is nearer
        their next waypoint than their target, and whose straight way there is free, take
        it: a waypoint a tick. The controller should forget its old target for those returned."""
        occupancy = self.routes.occupancy
        if occupancy is None:
            return []
        rows: list[int] = []
        progresses: list[RouteProgress] = []
        ways = []
        for k, rid in enumerate(self.fleet.ids):
            slot = self.fleet.slots[rid]
            progress = slot.progress
            if slot.state is RobotState.RUNNING and progress is not None and not progress.on_last:
                rows.append(k)
                progresses.append(progress)
                ways.append(progress.target_and_next)
        if not rows:
            return []
        way = np.array(ways)  # (M, 2, 2): each robot's target and the waypoint after it
        at = points[rows]
        nearer = ((way[:, 1] - at) ** 2).sum(axis=1) < ((way[:, 0] - at) ** 2).sum(axis=1)
        if not nearer.any():
            return []
        chosen = np.flatnonzero(nearer)
        here = np.ascontiguousarray(self.poses.poses[[rows[c] for c in chosen], :2], dtype=np.float64)
        ends = np.ascontiguousarray(way[chosen, 1], dtype=np.float64)
        free = segments_free(here, ends, jump_grid(occupancy), occupancy.resolution_m)
        taken: list[int] = []
        for c, ok in zip(chosen, free, strict=True):
            if ok:
                progresses[c].take_next()
                taken.append(rows[c])
        return taken

    def _route_from(
        self,
        rid: int,
        here: np.ndarray,
        start: np.ndarray,
        occupancy: OccupancyMap,
        goal: np.ndarray,
        replans: int,
    ) -> PlanResult | None:
        """A route to ``goal`` from ``start`` on ``occupancy``, from ``here`` where the robot
        stands if that is not ``start`` (it drives there first); None if none is found yet."""
        try:
            result = plan_route(occupancy, start, goal, self.params, seed=self.seed + replans + 1)
        except PlanningError as exc:
            log.info("robot %d has no new route yet: %s", rid, exc)
            return None
        if not result.solved:
            return None
        if start is here:
            return result
        step = float(np.linalg.norm(start - here))
        return dataclasses.replace(result, route=np.vstack([here, result.route]), cost=result.cost + step)

    @staticmethod
    def _step_out(here: np.ndarray, grid: np.ndarray, res: float) -> np.ndarray | None:
        """The nearest free point on rings round ``here`` (inside the guard band), or None."""
        angles = np.linspace(0.0, 2 * np.pi, 16, endpoint=False)
        for radius in STEP_OUT_M:
            for angle in angles:
                x, y = here[0] + radius * np.cos(angle), here[1] + radius * np.sin(angle)
                if point_free(float(x), float(y), grid, res):
                    return np.array([x, y])
        return None

    def _discs(self, at: np.ndarray, centres: list[np.ndarray]) -> list[tuple[float, float, float]]:
        """The holders as discs for a route from ``at``: full width, shrunk where ``at`` is nearer."""
        discs = []
        for centre in centres:
            room = (
                float(np.linalg.norm(centre - at))
                - self.guard_m
                - 2 * self.config.perception.grid_resolution_m
            )
            discs.append((float(centre[0]), float(centre[1]), max(min(self.disc_radius_m, room), 0.0)))
        return discs

    def _step_back(self, here: np.ndarray, centres: list[np.ndarray], occupancy: OccupancyMap) -> np.ndarray:
        """Where the new route starts: ``here``, or, inside the lane of the nearest holder,
        the point straight back from it where a full-width pass begins (when ``occupancy``,
        the map with the holders as seen from ``here``, and the other holders leave the way
        there free)."""
        nearest = min(centres, key=lambda c: float(np.linalg.norm(c - here)))
        gap = float(np.linalg.norm(nearest - here))
        if gap >= self.pass_from_m or gap == 0.0:
            return here
        back = here + (here - nearest) / gap * (self.pass_from_m - gap)
        grid, res = jump_grid(occupancy), occupancy.resolution_m
        others = [c for c in centres if c is not nearest]
        if (
            not point_free(float(back[0]), float(back[1]), grid, res)
            or not segment_free(float(here[0]), float(here[1]), float(back[0]), float(back[1]), grid, res)
            or any(float(np.linalg.norm(c - back)) < self.pass_from_m for c in others)
        ):
            return here
        return back
