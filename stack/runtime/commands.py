"""The command surface: what an operator (the CLI, the console, an environment) may ask.

Plan one robot or all, start, stop, override, drive by hand, ask a battery,
stop all. Each command checks the robot's shown state against
:data:`stack.runtime.fleet.RULES` and refuses, with the reason, what does not
fit (:class:`CommandRefused`); a refusal is also published as an event.

Commands act between iterations of the loop. Code on the loop's thread calls
the methods directly; another thread (a web server) calls :meth:`submit`,
which queues the call for the loop to run before its next tick and returns
a future with the result or the refusal.

Planning takes seconds where a tick takes milliseconds: :meth:`plan_later` and
:meth:`plan_all_later` check the command now, plan beside the loop
(:mod:`stack.runtime.planning_jobs`) and install the route between two ticks
when it is ready; :meth:`cancel_plan` stops one. :meth:`plan` and
:meth:`plan_all` plan at once, for a caller with no loop running yet.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from concurrent.futures import Future
from typing import Any

import numpy as np

from stack.config.schema import ArenaConfig, PlannerConfig
from stack.kinematics import DiffDrive
from stack.occupancy import OccupancyMap
from stack.planning.fleet import FleetPlan, FleetPlanner, RobotTask
from stack.planning.planner import plan_route
from stack.planning.result import PlanningError, PlanResult
from stack.planning.search import ProgressCallback
from stack.runtime.backend import Clock, Radio
from stack.runtime.call_queue import CallQueue
from stack.runtime.events import CommandRefusedEvent, DeviceLost, EventBus
from stack.runtime.fleet import RULES, CommandRefused, Fleet, RobotSlot, RobotState
from stack.runtime.planning_jobs import PlanningJobs
from stack.runtime.poses import FleetPoses
from stack.runtime.routes import Routes
from stack.safety.base import SafetyFilter

log = logging.getLogger(__name__)

__all__ = ["CommandRefused", "CommandSurface"]

NEEDS: dict[str, frozenset[str]] = {
    "coordinator": frozenset({"start", "drive", "override", "battery"}),
    "camera": frozenset({"plan", "start", "drive", "override"}),
}
"""The commands a lost device takes away: without the coordinator no robot can be told to
move; without the camera nobody knows where they are."""


class CommandSurface:
    def __init__(
        self,
        config: ArenaConfig,
        fleet: Fleet,
        poses: FleetPoses,
        routes: Routes,
        safety: SafetyFilter,
        radio: Radio,
        clock: Clock,
        bus: EventBus,
    ) -> None:
        self.config = config
        self.fleet, self.poses, self.routes, self.safety = fleet, poses, routes, safety
        self.radio, self.clock, self.bus = radio, clock, bus
        self.max_speed_m_s = DiffDrive.from_config(config.robot).max_speed_m_s
        self._inbox = CallQueue()
        self.jobs = PlanningJobs(self._inbox.put)
        """Plans running beside the loop."""
        self.lost: DeviceLost | None = None
        """The device the mission lost (set by the mission): the commands it takes away are
        refused, saying so, until the devices are opened again."""

    def plans_below_loop_while(self, rule: Callable[[], bool]) -> None:
        """Plans started while ``rule()`` holds run below the loop's priority (the loop's own
        rule: :meth:`~stack.runtime.loop.MissionLoop.keeps_wall_time`)."""
        self.jobs.below_loop = rule

    # --------------------------------------------------------- from threads
    def submit(self, command: str, *args: Any, **kwargs: Any) -> Future:
        """Queue ``command(*args, **kwargs)`` for the loop's thread; the future holds its result
        or its :class:`CommandRefused`."""
        method = getattr(self, command, None)
        if command.startswith("_") or command in ("submit", "run_pending") or not callable(method):
            raise CommandRefused(f"no command {command!r}")
        return self._inbox.put(lambda: method(*args, **kwargs))

    def run_pending(self) -> int:
        """Run the queued commands (on the loop's thread, between ticks); returns how many."""
        return self._inbox.run_pending()

    # ------------------------------------------------------------- commands
    def _devices(self, command: str, robot_id: int) -> None:
        """Refuse a command the lost device took away."""
        lost = self.lost
        if lost is not None and command in NEEDS[lost.what]:
            self.fleet.slot(robot_id)
            raise self._refused(
                command, f"robot {robot_id}: the {lost.what} was lost at {lost.t_s:.2f} s: reconnect first"
            )

    def _check(self, command: str, robot_id: int) -> RobotSlot:
        self._devices(command, robot_id)
        try:
            return self.fleet.check(command, robot_id, self.safety.open)
        except CommandRefused as exc:
            self._refused(command, str(exc))
            raise

    def _refused(self, command: str, reason: str) -> CommandRefused:
        """Publish the refusal; returns the exception to raise."""
        self.bus.publish(CommandRefusedEvent(self.clock.now(), command, reason))
        return CommandRefused(reason)

    def plan(
        self,
        robot_id: int,
        goal_m: tuple[float, float] | np.ndarray,
        *,
        start_m: tuple[float, float] | np.ndarray | None = None,
        params: PlannerConfig | None = None,
        progress: ProgressCallback | None = None,
    ) -> PlanResult:
        """Plan a route to ``goal_m`` from ``start_m`` (default: where the robot stands) now;
        ``progress`` is shown the tree as it grows."""
        start, goal = self._plan_request(robot_id, goal_m, start_m)
        try:
            result = self.routes.plan_one(
                robot_id, start, goal, params or self.config.planner, self.routes.seed, progress
            )
        except PlanningError as exc:
            raise self._refused("plan", f"robot {robot_id}: {exc}") from None
        self._install(robot_id, goal, result)
        return result

    def plan_later(
        self,
        robot_id: int,
        goal_m: tuple[float, float] | np.ndarray,
        *,
        start_m: tuple[float, float] | np.ndarray | None = None,
        params: PlannerConfig | None = None,
        progress: ProgressCallback | None = None,
    ) -> Future[PlanResult]:
        """:meth:`plan` beside the loop: checked now, planned on the map as it is now (the
        other robots where they stand), installed between two ticks when it is ready. The
        future holds the result, or the refusal (the plan failed, was cancelled, or the robot
        moved on meanwhile)."""
        start, goal = self._plan_request(robot_id, goal_m, start_m)
        problem = self.routes.map_for(robot_id)
        settings, seed = params or self.config.planner, self.routes.seed

        def install(result: PlanResult) -> None:
            self._check("plan", robot_id)
            self._install(robot_id, goal, result)

        args = (problem, start, goal, settings, seed, robot_id)
        return self.jobs.start((robot_id,), plan_one_route, args, install, progress).future

    def _plan_request(
        self,
        robot_id: int,
        goal_m: tuple[float, float] | np.ndarray,
        start_m: tuple[float, float] | np.ndarray | None,
    ) -> tuple[np.ndarray, np.ndarray]:
        self._check("plan", robot_id)
        self._not_planning("plan", robot_id)
        if self.routes.occupancy is None:
            raise self._refused("plan", "no map yet: survey the table first")
        k = self.fleet.index[robot_id]
        start = np.asarray(start_m if start_m is not None else self.poses.poses[k, :2], dtype=float)
        return start, np.asarray(goal_m, dtype=float)

    def _install(self, robot_id: int, goal: np.ndarray, result: PlanResult) -> None:
        slot = self.fleet.slots[robot_id]
        slot.goal_m = goal
        slot.first_plan = None
        self.routes.install(robot_id, result, self.clock.now())

    def _not_planning(self, command: str, robot_id: int) -> None:
        if self.jobs.busy(robot_id):
            raise self._refused(
                command, f"robot {robot_id}: its route is still being planned (cancel the plan or wait)"
            )

    def cancel_plan(self, robot_id: int) -> None:
        """Stop the plan running for this robot; nothing of it is installed."""
        self.fleet.slot(robot_id)
        if not self.jobs.cancel(robot_id):
            raise self._refused("cancel_plan", f"robot {robot_id}: no plan is running for it")

    def _fleet_tasks(self) -> list[RobotTask]:
        poses = self.poses.poses
        return [
            RobotTask(rid, tuple(poses[self.fleet.index[rid], :2]), tuple(slot.goal_m))
            for rid, slot in self.fleet.slots.items()
            if slot.goal_m is not None
            and slot.state in (RobotState.IDLE, RobotState.ROUTED)
            and not self.jobs.busy(rid)
        ]

    def plan_all(self, params: PlannerConfig | None = None) -> FleetPlan:
        """Plan every idle or routed robot that has a goal, from where it stands, in parallel."""
        now = self.clock.now()
        plan = self.routes.plan_fleet(self._fleet_tasks(), params or self.config.planner, now)
        self._install_fleet(plan, now)
        return plan

    def plan_all_later(self, params: PlannerConfig | None = None) -> Future[FleetPlan]:
        """:meth:`plan_all` beside the loop; a robot that started or was driven meanwhile keeps
        what it had and its route is left out."""
        tasks = self._fleet_tasks()
        settings = params or self.config.planner

        def install(plan: FleetPlan) -> None:
            now = self.clock.now()
            self.routes.take_fleet_plan(plan, now)
            plannable = RULES["plan"].accepted
            moved_on = {rid for rid in robots if self.fleet.shown(rid, self.safety.open) not in plannable}
            for outcomes in (plan.results, plan.errors):
                for rid in moved_on & set(outcomes):
                    del outcomes[rid]
            self._install_fleet(plan, now)

        robots = tuple(task.robot_id for task in tasks)
        routes = self.routes
        args = (self.config, routes.obstacles, tasks, settings, routes.seed, routes.occupancy)
        return self.jobs.start(robots, plan_fleet_routes, args, install).future

    def _install_fleet(self, plan: FleetPlan, now: float) -> None:
        for rid, result in plan.results.items():
            self.routes.install(rid, result, now)
        for rid, error in plan.errors.items():
            self.fleet.move(rid, RobotState.FAILED, now, f"no route: {error}")
            log.warning("robot %d failed: no route: %s", rid, error)

    def aim_all(self) -> list[int]:
        """Give every idle robot with a goal the straight line to it as its route, unplanned,
        for a controller that finds its own way there (a lab program); returns their ids."""
        from stack.planning.result import PlanResult

        now = self.clock.now()
        aimed = []
        for rid, slot in self.fleet.slots.items():
            if slot.goal_m is None or slot.state != RobotState.IDLE:
                continue
            start = self.poses.poses[self.fleet.index[rid], :2]
            self.routes.install(rid, PlanResult.straight(start, slot.goal_m, planner="direct"), now)
            aimed.append(rid)
        return aimed

    def start(self, robot_id: int) -> None:
        self._check("start", robot_id)
        self._not_planning("start", robot_id)
        self.fleet.apply("start", robot_id, self.clock.now())

    def start_all(self) -> list[int]:
        """Start every routed robot; returns their ids."""
        started = [rid for rid, slot in self.fleet.slots.items() if slot.state == RobotState.ROUTED]
        for rid in started:
            self.start(rid)
        return started

    def stop(self, robot_id: int) -> None:
        self._check("stop", robot_id)
        self._halt(robot_id)

    def _halt(self, robot_id: int) -> None:
        slot = self.fleet.slots[robot_id]
        slot.manual = None
        now = self.clock.now()
        self.fleet.move(robot_id, RobotState.ROUTED if slot.progress is not None else RobotState.IDLE, now)
        self.safety.release(robot_id, now)
        self.routes.controller.reset(np.array([self.fleet.index[robot_id]]))

    def stop_all(self) -> None:
        """Every robot gets a stop on the radio now; moving ones become routed (or idle)."""
        self.radio.stop_all()
        for rid, slot in self.fleet.slots.items():
            if slot.state in (RobotState.RUNNING, RobotState.MANUAL):
                self._halt(rid)

    def override(self, robot_id: int) -> None:
        """Release a robot the safety filter holds (the operator has decided)."""
        self._check("override", robot_id)
        self.safety.override(robot_id, self.clock.now())

    def drive(self, robot_id: int, v_m_s: float, w_rad_s: float) -> None:
        """Drive by hand; the command lapses after ``safety.manual_timeout_s`` (dead man)."""
        slot = self._check("drive", robot_id)
        for name, value in (("v", v_m_s), ("w", w_rad_s)):
            if not np.isfinite(value):
                raise self._refused("drive", f"{name} must be a finite number, got {value}")
        if abs(v_m_s) > self.max_speed_m_s:
            raise self._refused(
                "drive", f"v = {v_m_s} m/s is beyond the robot's {self.max_speed_m_s:.3f} m/s"
            )
        now = self.clock.now()
        self.fleet.apply("drive", robot_id, now)
        slot.manual = (float(v_m_s), float(w_rad_s), now + self.config.safety.manual_timeout_s)

    def battery(self, robot_id: int) -> None:
        """Ask a robot for its battery voltage; the reply comes as a BatteryRead event."""
        self._devices("battery", robot_id)
        self.radio.request_battery(robot_id)


def plan_one_route(
    problem: OccupancyMap,
    start: np.ndarray,
    goal: np.ndarray,
    settings: PlannerConfig,
    seed: int,
    robot_id: int,
    *,
    progress: ProgressCallback | None = None,
) -> PlanResult:
    """One robot's route, in a planning process (:meth:`CommandSurface.plan_later`)."""
    try:
        return plan_route(problem, start, goal, settings, seed=seed, progress=progress)
    except PlanningError as exc:
        raise CommandRefused(f"robot {robot_id}: {exc}") from None


def plan_fleet_routes(
    config: ArenaConfig,
    obstacles: list[np.ndarray],
    tasks: list[RobotTask],
    settings: PlannerConfig,
    seed: int,
    base: OccupancyMap | None,
    *,
    progress: ProgressCallback | None = None,
) -> FleetPlan:
    """The fleet's routes, one after another in a planning process
    (:meth:`CommandSurface.plan_all_later`)."""
    with FleetPlanner(config, workers=1) as planner:
        return planner.plan(obstacles, tasks, params=settings, seed=seed, base=base)
