"""The mission: one loop for all robots, the same on the twin and on the table.

Each iteration, paced by the camera: read a frame, perceive the robots (or,
when asked for by name, take true poses), update the collision monitor, run
every robot's controller, turn (v, w) into wheel RPM, send the wheel commands.
The operator's commands (plan, start, stop, override, manual drive, battery,
stop all) act between iterations and refuse, with a reason, what does not fit
a robot's state.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from stack.config.schema import ArenaConfig, PlannerConfig
from stack.control.controllers import PIDState, make_controller
from stack.control.route import RouteProgress, subdivide
from stack.geometry import wrap_angle
from stack.kinematics import DiffDrive
from stack.metrics.run_metrics import ise, path_length, total_variation
from stack.perception.occupancy import OccupancyMap, build_map, guard_band_m, robot_radius_m
from stack.perception.pipeline import Perception
from stack.perception.types import Observation
from stack.planning.crossings import Crossing
from stack.planning.fleet import FleetPlanner, RobotTask
from stack.planning.planner import plan_route
from stack.planning.result import PlanningError, PlanResult
from stack.runtime.backend import Camera, Clock, Radio
from stack.runtime.messages import BatteryReading, Delivery, Frame, WheelCommand
from stack.runtime.records import RunRecords
from stack.safety.monitor import CollisionMonitor, HoldReason

log = logging.getLogger(__name__)


class RobotState(Enum):
    IDLE = "idle"
    ROUTED = "routed"
    RUNNING = "running"
    HELD = "held"
    OVERRIDDEN = "overridden"
    MANUAL = "manual"
    DONE = "done"
    FAILED = "failed"


FOLLOWING = {RobotState.RUNNING, RobotState.HELD, RobotState.OVERRIDDEN}
REPLAN_NODES = 400
REPLAN_RETRY_S = 1.0
"""After a replanning attempt finds no way round, wait this long before the next [s]."""


class CommandRefused(ValueError):
    """An operator command that does not fit the robot or its state; the message says why."""


@dataclass
class RobotSlot:
    robot_id: int
    goal_m: np.ndarray | None
    state: RobotState = RobotState.IDLE
    reason: str = ""
    plan: PlanResult | None = None
    """The route it follows now (after any replanning)."""
    first_plan: PlanResult | None = None
    """The route it was first given."""
    progress: RouteProgress | None = None
    finished_s: float | None = None
    manual: tuple[float, float, float] | None = None
    """(v, w, until_s) of the last manual drive command."""
    replans: int = 0
    next_replan_s: float = -math.inf
    """A failed replanning attempt is not repeated before this time."""


@dataclass
class MissionReport:
    duration_s: float
    wall_s: float
    iterations: int
    robots: dict[int, dict]
    holds: list[dict]
    crossings: list[dict]
    fleet: dict = field(default_factory=dict)


class Mission:
    def __init__(
        self,
        config: ArenaConfig,
        camera: Camera,
        radio: Radio,
        clock: Clock,
        *,
        controller: str | None = None,
        truth: Callable[[], np.ndarray] | None = None,
        seed: int = 0,
        planner_workers: int | None = None,
        on_tick: Callable[[Mission, Frame | None, Observation | None], None] | None = None,
    ) -> None:
        self.config = config
        self.camera, self.radio, self.clock = camera, radio, clock
        self.truth = truth
        self.seed = seed
        self.on_tick = on_tick
        self.ids = [r.id for r in config.scenario.robots]
        self._index = {rid: k for k, rid in enumerate(self.ids)}
        self.slots = {
            r.id: RobotSlot(r.id, None if r.goal_xy_m is None else np.array(r.goal_xy_m))
            for r in config.scenario.robots
        }
        n = len(self.ids)
        robot = config.robot
        self.kinematics = DiffDrive.from_config(robot)
        self.controller_kind = controller or config.control.controller
        self.controller = make_controller(config.control, robot.control_offset_m, self.controller_kind)
        self.pid_state = PIDState.zeros(n)
        self.monitor = CollisionMonitor(config.safety, self.ids, robot_radius_m(config))
        self.perception = Perception(config, track=True)
        self.fleet_planner = FleetPlanner(config, workers=planner_workers)
        self.poses = np.zeros((n, 3))
        self.unwrapped = np.zeros(n)
        self.last_seen_s = np.full(n, -math.inf)
        self.last_tick_s = np.full(n, math.nan)
        self.last_v = np.zeros(n)
        self.radio_failures = np.zeros(n, int)
        """Frames in a row whose delivery failed, per robot."""
        self.last_frame_s = -math.inf
        self.camera_stopped = False
        self.obstacles: list[np.ndarray] = []
        self.occupancy: OccupancyMap | None = None
        self.crossings: list[Crossing] = []
        self.records = RunRecords()
        self.batteries: dict[int, BatteryReading] = {}
        self.iterations = 0
        self.started_s = 0.0

    # ------------------------------------------------------------ set-up
    def survey(self, max_frames: int = 90) -> Observation:
        """Read frames until the table is calibrated and every robot seen; build the map."""
        for _ in range(max_frames):
            frame = self.camera.read()
            if frame is None:
                continue
            observation = self.perception.process(frame, obstacles=True)
            self._take_poses(observation, frame.t_s)
            if observation.calibrated and set(self.ids) <= set(observation.robots):
                self.obstacles = observation.obstacles
                self.occupancy = self._build_map()
                self.last_frame_s = frame.t_s
                return observation
        missing = sorted(rid for rid in self.ids if self.last_seen_s[self._index[rid]] == -math.inf)
        raise RuntimeError(
            f"survey failed after {max_frames} frames: "
            + (
                "the table is not calibrated"
                if not self.perception.calibration.calibrated
                else f"robots {missing} not seen"
            )
        )

    def _build_map(self) -> OccupancyMap:
        config = self.config
        return build_map(
            self.obstacles,
            width_m=config.table.width_m,
            height_m=config.table.height_m,
            resolution_m=config.perception.grid_resolution_m,
            guard_m=guard_band_m(config),
        )

    def _map(self, discs: list[tuple[float, float, float]]) -> OccupancyMap:
        """The surveyed map with other robots as discs."""
        assert self.occupancy is not None, "survey first"
        return self.occupancy.with_discs(discs)

    def plan_all(self, params: PlannerConfig | None = None) -> None:
        """Plan every robot with a goal from its current pose, in parallel; check crossings."""
        tasks = [
            RobotTask(rid, tuple(self.poses[self._index[rid], :2]), tuple(slot.goal_m))
            for rid, slot in self.slots.items()
            if slot.goal_m is not None and slot.state in (RobotState.IDLE, RobotState.ROUTED)
        ]
        plan = self.fleet_planner.plan(self.obstacles, tasks, params=params, seed=self.seed)
        for rid, result in plan.results.items():
            self._set_route(rid, result)
        for rid, error in plan.errors.items():
            self._fail(rid, f"no route: {error}")
        self.crossings = plan.crossings
        for crossing in plan.crossings:
            log.info(
                "routes of robots %d and %d %s at (%.3f, %.3f) m",
                crossing.robot_a,
                crossing.robot_b,
                "cross" if crossing.kind == "cross" else "pass close",
                *crossing.point_m,
            )

    def _set_route(self, rid: int, result: PlanResult) -> None:
        slot = self.slots[rid]
        slot.plan = result
        if slot.first_plan is None:
            slot.first_plan = result
        if not result.solved:
            self._fail(
                rid, f"no route to the goal: the closest branch ends {result.goal_distance_m:.3f} m short"
            )
            return
        route = result.route
        if self.controller_kind == "ik":
            route = subdivide(route, self.config.control.ik_segment_m)
        slot.progress = RouteProgress(
            route, self.config.control.waypoint_radius_m, self.config.control.goal_tolerance_m
        )
        if slot.state in (RobotState.IDLE, RobotState.ROUTED, RobotState.FAILED):
            slot.state = RobotState.ROUTED
        self.pid_state.reset(np.array([self._index[rid]]))

    def _fail(self, rid: int, why: str) -> None:
        slot = self.slots[rid]
        slot.state = RobotState.FAILED
        slot.reason = why
        log.warning("robot %d failed: %s", rid, why)

    # ---------------------------------------------------------- commands
    def _slot(self, robot_id: int) -> RobotSlot:
        if robot_id not in self.slots:
            raise CommandRefused(f"no robot {robot_id}: the robots are {self.ids}")
        return self.slots[robot_id]

    def plan(self, robot_id: int, goal_m, *, start_m=None, params: PlannerConfig | None = None) -> PlanResult:
        slot = self._slot(robot_id)
        if slot.state in FOLLOWING or slot.state == RobotState.MANUAL:
            raise CommandRefused(
                f"robot {robot_id} is {slot.state.value}: stop it before planning a new route"
            )
        if self.occupancy is None:
            raise CommandRefused("no map yet: survey the table first")
        start = np.asarray(
            start_m if start_m is not None else self.poses[self._index[robot_id], :2], dtype=float
        )
        others = [
            (*self.poses[k, :2], robot_radius_m(self.config))
            for k, rid in enumerate(self.ids)
            if rid != robot_id
        ]
        try:
            result = plan_route(
                self._map(others), start, goal_m, params or self.config.planner, seed=self.seed
            )
        except PlanningError as exc:
            raise CommandRefused(f"robot {robot_id}: {exc}") from None
        slot.goal_m = np.asarray(goal_m, dtype=float)
        slot.state = RobotState.IDLE
        slot.first_plan = None
        self._set_route(robot_id, result)
        return result

    def start(self, robot_id: int) -> None:
        slot = self._slot(robot_id)
        if slot.state != RobotState.ROUTED:
            hint = "plan a route first" if slot.state in (RobotState.IDLE, RobotState.DONE) else ""
            raise CommandRefused(
                f"robot {robot_id} is {slot.state.value}, not routed{': ' + hint if hint else ''}"
            )
        slot.state = RobotState.RUNNING
        slot.reason = ""

    def start_all(self) -> None:
        for rid, slot in self.slots.items():
            if slot.state == RobotState.ROUTED:
                self.start(rid)

    def stop(self, robot_id: int) -> None:
        slot = self._slot(robot_id)
        if slot.state not in FOLLOWING and slot.state != RobotState.MANUAL:
            raise CommandRefused(f"robot {robot_id} is {slot.state.value}: it is not moving")
        slot.state = RobotState.ROUTED if slot.progress is not None else RobotState.IDLE
        slot.manual = None
        self.pid_state.reset(np.array([self._index[robot_id]]))

    def override(self, robot_id: int) -> None:
        slot = self._slot(robot_id)
        if slot.state != RobotState.HELD:
            raise CommandRefused(
                f"robot {robot_id} is {slot.state.value}: only a robot held by the monitor can be overridden"
            )
        self.monitor.override(robot_id, self.clock.now())
        slot.state = RobotState.RUNNING

    def drive(self, robot_id: int, v_m_s: float, w_rad_s: float) -> None:
        """Manual drive; the command lapses after ``safety.manual_timeout_s`` (dead man)."""
        slot = self._slot(robot_id)
        if slot.state in FOLLOWING:
            raise CommandRefused(f"robot {robot_id} is {slot.state.value}: stop it before driving it by hand")
        limit = self.kinematics.max_speed_m_s
        if abs(v_m_s) > limit:
            raise CommandRefused(f"v = {v_m_s} m/s is beyond the robot's {limit:.3f} m/s")
        slot.state = RobotState.MANUAL
        slot.manual = (float(v_m_s), float(w_rad_s), self.clock.now() + self.config.safety.manual_timeout_s)

    def battery(self, robot_id: int) -> None:
        """Ask for a robot's battery voltage; the reply lands in ``batteries``."""
        self._slot(robot_id)
        self.radio.request_battery(robot_id)

    def stop_all(self) -> None:
        self.radio.stop_all()
        for rid, slot in self.slots.items():
            if slot.state in FOLLOWING or slot.state == RobotState.MANUAL:
                self.stop(rid)

    # -------------------------------------------------------------- loop
    def _take_poses(self, observation: Observation, t_s: float) -> None:
        for rid, pose in observation.robots.items():
            k = self._index.get(rid)
            if k is None:
                continue
            self.poses[k] = pose.x_m, pose.y_m, pose.heading_rad
            self.unwrapped[k] = (
                pose.heading_unwrapped_rad if pose.heading_unwrapped_rad is not None else pose.heading_rad
            )
            self.last_seen_s[k] = t_s

    def tick(self) -> None:
        """One iteration of the loop."""
        frame: Frame | None = None
        observation: Observation | None = None
        if self.truth is None:
            frame = self.camera.read()
            now = self.clock.now()
            if frame is not None:
                self.last_frame_s = frame.t_s
                observation = self.perception.process(frame, obstacles=False)
                self._take_poses(observation, frame.t_s)
        else:
            now = self.clock.now() + 1.0 / self.config.camera.fps
            self.clock.sleep_until(now)
            true = self.truth()
            self.poses[:] = true
            self.unwrapped += wrap_angle(true[:, 2] - self.unwrapped)
            self.last_seen_s[:] = now
            self.last_frame_s = now
        self._control(now)
        if self.on_tick is not None:
            self.on_tick(self, frame, observation)
        self.iterations += 1

    def _control(self, now: float) -> None:
        safety = self.config.safety
        if now - self.last_frame_s > safety.camera_timeout_s:
            if not self.camera_stopped:
                log.warning("no camera frame for %.2f s: stopping every robot", now - self.last_frame_s)
                self.radio.stop_all()
                self.camera_stopped = True
            for rid, slot in self.slots.items():
                if slot.state in FOLLOWING:
                    slot.state = RobotState.HELD
                    self.monitor.stop_for(rid, HoldReason.CAMERA, now)
            return
        self.camera_stopped = False
        seen = now - self.last_seen_s <= safety.pose_timeout_s
        states = [self.slots[rid].state for rid in self.ids]
        active = np.array([s in FOLLOWING for s in states])
        reachable = self.radio_failures < self.config.radio.unreachable_after
        self.monitor.update(self.poses, seen, active, np.where(self.last_v < 0, -1.0, 1.0), now, reachable)
        self._replan_held(now)

        point = self.controller.control_point(self.poses)
        targets = point.copy()
        for k, rid in enumerate(self.ids):
            slot = self.slots[rid]
            if slot.state in FOLLOWING and slot.progress is not None:
                if slot.progress.advance(point[k]):
                    self.pid_state.reset(np.array([k]))
                if slot.progress.on_last and slot.progress.arrived(point[k]):
                    slot.state = RobotState.DONE
                    slot.finished_s = now - self.started_s
                    self.monitor.release(rid, now)
                targets[k] = slot.progress.target
        dt = np.where(np.isnan(self.last_tick_s), 1.0 / self.config.camera.fps, now - self.last_tick_s)
        self.last_tick_s[:] = now
        v, w, heading_error = self.controller(self.poses, targets, dt, self.pid_state)

        for k, rid in enumerate(self.ids):
            slot = self.slots[rid]
            if slot.state in FOLLOWING:
                if self.monitor.stop[k]:
                    slot.state = RobotState.HELD
                    slot.reason = self.monitor.open[rid].reason.value if rid in self.monitor.open else ""
                elif slot.state == RobotState.HELD:
                    slot.state = RobotState.RUNNING
                    slot.reason = ""
            if slot.state == RobotState.MANUAL:
                if slot.manual is not None and now <= slot.manual[2]:
                    v[k], w[k] = slot.manual[0], slot.manual[1]
                else:
                    v[k] = w[k] = 0.0
            elif slot.state not in (RobotState.RUNNING, RobotState.OVERRIDDEN) or self.monitor.stop[k]:
                v[k] = w[k] = 0.0
            elif self.monitor.no_forward[k]:
                v[k] = min(v[k], 0.0)
            if not seen[k]:
                v[k] = w[k] = 0.0
        left, right = self.kinematics.saturate(*self.kinematics.wheel_rpm(v, w))
        self.last_v = v
        self.radio.send_wheels(
            [WheelCommand(rid, float(left[k]), float(right[k])) for k, rid in enumerate(self.ids)]
        )
        report = self.radio.poll()
        for reading in report.batteries:
            self.batteries[reading.robot_id] = reading
        for status in report.statuses:
            k = self._index.get(status.robot_id)
            if k is not None:
                self.radio_failures[k] = self.radio_failures[k] + 1 if status.status is Delivery.LOST else 0

        bearing = self.poses[:, 2] + heading_error
        for k, rid in enumerate(self.ids):
            slot = self.slots[rid]
            position_error = slot.progress.cross_track_m(point[k]) if slot.progress is not None else 0.0
            held = self.monitor.open.get(rid)
            self.records.add(
                rid,
                (
                    now - self.started_s,
                    *self.poses[k],
                    self.unwrapped[k],
                    *targets[k],
                    bearing[k],
                    heading_error[k] if slot.state in FOLLOWING else 0.0,
                    position_error,
                    v[k],
                    w[k],
                    left[k],
                    right[k],
                    slot.state.value,
                    held.reason.name.lower() if held else "",
                ),
            )

    def _replan_held(self, now: float) -> None:
        # The holders become discs that keep the route outside the gap rule's lane
        # round them: two body radii plus a clearance, less the guard band the
        # planner adds itself.
        guard = guard_band_m(self.config)
        radius = 2 * robot_radius_m(self.config) + self.config.safety.pass_clearance_m - guard
        cooling = {rid for rid, slot in self.slots.items() if now < slot.next_replan_s}
        for rid, holders in self.monitor.due_for_replan(now, cooling):
            slot = self.slots[rid]
            if slot.state not in FOLLOWING or slot.goal_m is None:
                continue
            slot.next_replan_s = now + REPLAN_RETRY_S
            k = self._index[rid]
            # Shrunk where the robot already stands closer (the gap rule still keeps
            # bodies apart).
            discs = []
            for h in holders:
                centre = self.poses[self._index[h], :2]
                room = (
                    float(np.linalg.norm(centre - self.poses[k, :2]))
                    - guard
                    - 2 * self.config.perception.grid_resolution_m
                )
                discs.append((*centre, max(min(radius, room), 0.0)))
            # A detour needs a smaller tree than a route across the table.
            params = self.config.planner.model_copy(
                update={"nodes": min(self.config.planner.nodes, REPLAN_NODES)}
            )
            try:
                result = plan_route(
                    self._map(discs),
                    self.poses[k, :2],
                    slot.goal_m,
                    params,
                    seed=self.seed + slot.replans + 1,
                )
            except PlanningError as exc:
                log.info("robot %d cannot replan yet: %s", rid, exc)
                continue
            if not result.solved:
                continue
            slot.replans += 1
            state = slot.state
            self._set_route(rid, result)
            slot.state = state
            self.monitor.replanned(rid, now)
            log.info("robot %d replanned around %s", rid, list(holders))

    # ------------------------------------------------------------- runs
    def run(self, duration_s: float, progress: Callable[[float], None] | None = None) -> MissionReport:
        """Loop until every robot is done or failed, or ``duration_s`` of backend time passes."""
        wall = time.perf_counter()
        self.started_s = self.clock.now()
        while self.clock.now() - self.started_s < duration_s:
            if all(
                s.state in (RobotState.DONE, RobotState.FAILED, RobotState.IDLE) for s in self.slots.values()
            ):
                break
            self.tick()
            if progress is not None:
                progress(self.clock.now() - self.started_s)
        self.radio.stop_all()
        self.monitor.end(self.clock.now())
        for slot in self.slots.values():
            if slot.state in FOLLOWING:
                self._fail(slot.robot_id, f"time ran out after {duration_s:.0f} s")
        return self.report(self.clock.now() - self.started_s, time.perf_counter() - wall)

    def report(self, duration_s: float, wall_s: float) -> MissionReport:
        robots = {}
        for rid in self.ids:
            slot = self.slots[rid]
            r = self.records
            if rid not in r.robots():
                continue
            t = r.column(rid, "t_s")
            until = slice(None) if slot.finished_s is None else t <= slot.finished_s + 1e-9
            t = t[until]
            xy = np.column_stack([r.column(rid, "x_m"), r.column(rid, "y_m")])[until]
            wheels = np.column_stack([r.column(rid, "left_rpm"), r.column(rid, "right_rpm")])[until]
            position_error = r.column(rid, "position_error_m")[until]
            heading_error = r.column(rid, "heading_error_rad")[until]
            holds = [h for h in self.monitor.log if h.robot_id == rid]
            robots[rid] = {
                "reached": slot.state == RobotState.DONE,
                "state": slot.state.value,
                "reason": slot.reason,
                "time_to_goal_s": slot.finished_s,
                "planned_length_m": None if slot.first_plan is None else round(slot.first_plan.cost, 4),
                "final_route_length_m": None if slot.plan is None else round(slot.plan.cost, 4),
                "driven_length_m": round(path_length(xy), 4),
                "ise_position_m2s": ise(position_error, t),
                "ise_heading_rad2s": ise(heading_error, t),
                "total_variation_rpm": total_variation(wheels),
                "max_heading_error_deg": float(np.degrees(np.abs(heading_error).max())) if len(t) else 0.0,
                "max_w_rad_s": float(np.abs(r.column(rid, "w_rad_s")[until]).max()) if len(t) else 0.0,
                "max_v_m_s": float(np.abs(r.column(rid, "v_m_s")[until]).max()) if len(t) else 0.0,
                "iterations": len(t),
                "monitor_stops": len(holds),
                "replans": slot.replans,
            }
        return MissionReport(
            duration_s=duration_s,
            wall_s=wall_s,
            iterations=self.iterations,
            robots=robots,
            holds=[h.as_json() for h in self.monitor.log],
            crossings=[c.as_json() for c in self.crossings],
            fleet={"real_time_factor": duration_s / wall_s if wall_s > 0 else math.inf},
        )

    def close(self) -> None:
        self.fleet_planner.close()
