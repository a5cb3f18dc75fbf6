"""Routes round the robots that hold a robot up, when the safety filter says it is due.

The holders become discs that keep the new route outside the gap rule's lane
round them: two body radii plus a clearance, less the guard band the planner
adds itself, shrunk where the robot already stands closer (the gap rule
still keeps bodies apart). A detour needs a smaller tree than a route across
the table. A robot whose attempt finds no way round waits ``REPLAN_RETRY_S``
before the next, and meanwhile does not hold back the others of its knot.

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
from stack.occupancy import OccupancyMap, guard_band_m, robot_radius_m
from stack.planning.collision import jump_grid, point_free, segment_free
from stack.planning.planner import plan_route
from stack.planning.result import PlanningError
from stack.runtime.fleet import Fleet, RobotState
from stack.runtime.poses import FleetPoses
from stack.runtime.routes import Routes
from stack.safety.base import SafetyFilter

log = logging.getLogger(__name__)

REPLAN_NODES = 400
REPLAN_RETRY_S = 1.0
"""After a replanning attempt finds no way round, wait this long before the next [s]."""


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
    ) -> None:
        self.config = config
        self.fleet, self.poses, self.routes, self.safety = fleet, poses, routes, safety
        self.seed = seed
        guard = guard_band_m(config)
        self.guard_m = guard
        self.disc_radius_m = 2 * robot_radius_m(config) + config.safety.pass_clearance_m - guard
        self.pass_from_m = (
            2 * robot_radius_m(config) + config.safety.min_gap_m + config.safety.pass_clearance_m
        )
        """How far from a holder a pass round it at full width can begin [m]."""
        self.params = config.planner.model_copy(update={"nodes": min(config.planner.nodes, REPLAN_NODES)})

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
            try:
                result = plan_route(
                    occupancy,
                    start,
                    slot.goal_m,
                    self.params,
                    seed=self.seed + slot.replans + 1,
                )
            except PlanningError as exc:
                log.info("robot %d cannot replan yet: %s", rid, exc)
                continue
            if not result.solved:
                continue
            if start is not here:
                step = float(np.linalg.norm(start - here))
                route = np.vstack([here, result.route])
                result = dataclasses.replace(result, route=route, cost=result.cost + step)
            self.routes.install(rid, result, now_s, replanned=True)
            self.safety.replanned(rid, now_s)
            log.info("robot %d replanned around %s", rid, list(holders))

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
