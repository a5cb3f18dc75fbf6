"""Routes round the robots that hold a robot up, when the safety filter says it is due.

The holders become discs that keep the new route outside the gap rule's lane
round them: two body radii plus a clearance, less the guard band the planner
adds itself, shrunk where the robot already stands closer (the gap rule
still keeps bodies apart). A detour needs a smaller tree than a route across
the table. A robot whose attempt finds no way round waits ``REPLAN_RETRY_S``
before the next, and meanwhile does not hold back the others of its knot.
"""

from __future__ import annotations

import logging

import numpy as np

from stack.config.schema import ArenaConfig
from stack.perception.occupancy import guard_band_m, robot_radius_m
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
            k = self.fleet.index[rid]
            discs = []
            for h in holders:
                centre = poses[self.fleet.index[h], :2]
                room = (
                    float(np.linalg.norm(centre - poses[k, :2]))
                    - self.guard_m
                    - 2 * self.config.perception.grid_resolution_m
                )
                discs.append((*centre, max(min(self.disc_radius_m, room), 0.0)))
            try:
                result = plan_route(
                    self.routes.map_with(discs),
                    poses[k, :2],
                    slot.goal_m,
                    self.params,
                    seed=self.seed + slot.replans + 1,
                )
            except PlanningError as exc:
                log.info("robot %d cannot replan yet: %s", rid, exc)
                continue
            if not result.solved:
                continue
            self.routes.install(rid, result, now_s, replanned=True)
            self.safety.replanned(rid, now_s)
            log.info("robot %d replanned around %s", rid, list(holders))
