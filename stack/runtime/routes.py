"""The mission's routes: the surveyed map, planning one robot or all, and installing a route.

Installing is the one place a route becomes a robot's: the controller
prepares its waypoints (the IK controller cuts them short), the robot's
progress starts at the first, the controller forgets that robot's memory,
and a :class:`RoutePlanned` event goes out.
"""

from __future__ import annotations

import logging

import numpy as np

from stack.config.schema import ArenaConfig, PlannerConfig
from stack.control.base import Steering
from stack.control.route import RouteProgress
from stack.occupancy import OccupancyMap, robot_radius_m
from stack.planning.crossings import Crossing
from stack.planning.fleet import FleetPlan, FleetPlanner, RobotTask
from stack.planning.planner import plan_route
from stack.planning.result import PlanResult
from stack.planning.search import ProgressCallback
from stack.runtime.events import CrossingsFound, EventBus, RoutePlanned
from stack.runtime.fleet import Fleet, RobotState
from stack.runtime.poses import FleetPoses
from stack.runtime.survey import Survey

log = logging.getLogger(__name__)


class Routes:
    def __init__(
        self,
        config: ArenaConfig,
        fleet: Fleet,
        poses: FleetPoses,
        controller: Steering,
        bus: EventBus,
        *,
        seed: int = 0,
        planner_workers: int | None = None,
    ) -> None:
        self.config = config
        self.fleet, self.poses, self.controller, self.bus = fleet, poses, controller, bus
        self.seed = seed
        self.fleet_planner = FleetPlanner(config, workers=planner_workers)
        self.obstacles: list[np.ndarray] = []
        self.occupancy: OccupancyMap | None = None
        """The surveyed map with the guard band (None before the survey)."""
        self.crossings: list[Crossing] = []

    def take_survey(self, survey: Survey) -> None:
        self.obstacles = survey.obstacles
        self.occupancy = survey.occupancy

    def map_with(self, discs: list[tuple[float, float, float]]) -> OccupancyMap:
        """The surveyed map with (x, y, radius) discs added [m]."""
        if self.occupancy is None:
            raise RuntimeError("no map yet: survey the table first")
        return self.occupancy.with_discs(discs)

    def map_for(self, robot_id: int) -> OccupancyMap:
        """The map a route for this robot is planned on: the surveyed one with the other robots
        as discs where they stand now."""
        radius = robot_radius_m(self.config)
        xy = self.poses.poses[:, :2].tolist()
        others = [(xy[k][0], xy[k][1], radius) for k, rid in enumerate(self.fleet.ids) if rid != robot_id]
        return self.map_with(others)

    def plan_one(
        self,
        robot_id: int,
        start_m: np.ndarray,
        goal_m: np.ndarray,
        params: PlannerConfig,
        seed: int,
        progress: ProgressCallback | None = None,
    ) -> PlanResult:
        """One route on the map with the other robots as discs where they stand."""
        return plan_route(self.map_for(robot_id), start_m, goal_m, params, seed=seed, progress=progress)

    def plan_fleet(self, tasks: list[RobotTask], params: PlannerConfig, t_s: float) -> FleetPlan:
        """Every task in parallel (worker processes); then the routes' crossings."""
        plan = self.fleet_planner.plan(
            self.obstacles, tasks, params=params, seed=self.seed, base=self.occupancy
        )
        self.take_fleet_plan(plan, t_s)
        return plan

    def take_fleet_plan(self, plan: FleetPlan, t_s: float) -> None:
        """Keep a fleet plan's crossings and say them (on the loop's thread)."""
        self.crossings = plan.crossings
        for crossing in plan.crossings:
            log.info(
                "routes of robots %d and %d %s at (%.3f, %.3f) m",
                crossing.robot_a,
                crossing.robot_b,
                "cross" if crossing.kind == "cross" else "pass close",
                *crossing.point_m,
            )
        self.bus.publish(CrossingsFound(t_s, plan.crossings))

    def install(self, robot_id: int, result: PlanResult, t_s: float, *, replanned: bool = False) -> None:
        """Make ``result`` the robot's route. A first route (not a replan) leaves the robot
        routed, or failed when the plan did not reach the goal."""
        slot = self.fleet.slots[robot_id]
        slot.plan = result
        if slot.first_plan is None:
            slot.first_plan = result
        if not result.solved:
            self.fleet.move(
                robot_id,
                RobotState.FAILED,
                t_s,
                f"no route to the goal: the closest branch ends {result.goal_distance_m:.3f} m short",
            )
            log.warning("robot %d failed: %s", robot_id, slot.reason)
            return
        route = self.controller.prepare_route(result.route)
        control = self.config.control
        slot.progress = RouteProgress(route, control.waypoint_radius_m, control.goal_tolerance_m)
        if replanned:
            slot.replans += 1
        else:
            self.fleet.move(robot_id, RobotState.ROUTED, t_s)
        self.controller.reset(np.array([self.fleet.index[robot_id]]))
        self.bus.publish(RoutePlanned(t_s, robot_id, result, route, replanned))

    def close(self) -> None:
        self.fleet_planner.close()
