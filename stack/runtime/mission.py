"""The mission: one loop for all robots, the same on the twin and on the table.

Each iteration: sense (the pose source reads a frame and perceives, or takes
the truth), control (every running robot's controller towards its waypoint;
manual robots take the operator's command), safety (the filter maps the
wanted (v, w) to safe ones and owns the holds), actuate ((v, w) -> wheel RPM
-> radio), record. Between iterations the operator's queued commands run,
and robots held up long enough get a route round their holders.

The parts are built from the config's registry names (controller, safety
filter) and the backend given; each has one job:
:class:`~stack.runtime.poses.FleetPoses` (what the stack knows of where the
robots are), :class:`~stack.runtime.fleet.Fleet` (their states),
:class:`~stack.runtime.routes.Routes` (map, planning, installing routes),
:class:`~stack.runtime.replanner.Replanner`,
:class:`~stack.runtime.commands.CommandSurface`,
:class:`~stack.runtime.records.RunRecords` and the report builder.

The mission knows how to tick; :mod:`stack.runtime.loop` is what ticks it,
for every way a mission is run. On every way out of the loop (the end, an
exception, Ctrl-C) every robot is sent a stop.
"""

from __future__ import annotations

import dataclasses
import gc
import logging
import math
from collections.abc import Callable

import numpy as np

from stack.config.schema import ArenaConfig
from stack.control.base import Steering
from stack.control.registry import build_controller
from stack.control.route import RouteProgress
from stack.kinematics import DiffDrive
from stack.messages import BatteryReading, WheelCommand
from stack.perception.pipeline import Perception
from stack.runtime.backend import Backend
from stack.runtime.commands import CommandSurface
from stack.runtime.events import BatteryRead, DeviceLost, EventBus, HoldChanged, RobotFinished, Ticked
from stack.runtime.fleet import Fleet, RobotState
from stack.runtime.pose_source import FEEDBACKS, CameraPoses, PoseSource, Sensing, TruthPoses
from stack.runtime.poses import FleetPoses
from stack.runtime.prediction import PosePredictor
from stack.runtime.records import RunRecords, TickRow
from stack.runtime.replanner import Replanner
from stack.runtime.report import MissionReport
from stack.runtime.routes import Routes
from stack.runtime.snapshot import MissionSnapshot
from stack.runtime.stopping import StopOutcome, stop_and_confirm
from stack.runtime.survey import Survey, survey
from stack.runtime.timing_log import TimingLog
from stack.runtime.view import MissionView, view_of
from stack.safety.holds import Hold, HoldReason
from stack.safety.registry import build_safety_filter

log = logging.getLogger(__name__)


class Mission:
    def __init__(
        self,
        config: ArenaConfig,
        backend: Backend,
        *,
        feedback: str = "camera",
        controller: str | Steering | None = None,
        safety: str | None = None,
        seed: int = 0,
        planner_workers: int | None = None,
        bus: EventBus | None = None,
    ) -> None:
        """``feedback``: "camera" (perceive the frames) or "truth" (the backend's ground truth);
        ``controller`` and ``safety``: registry names instead of the config's (or a controller
        built elsewhere: a lab program's pilot)."""
        if feedback not in FEEDBACKS:
            raise ValueError(f"feedback must be one of {FEEDBACKS}, got {feedback!r}")
        if feedback == "truth" and backend.truth_feed is None:
            raise ValueError(f"the {backend.name} backend has no ground truth: use camera feedback")
        self.config = config
        self.backend = backend
        self.camera, self.radio, self.clock = backend.camera, backend.radio, backend.clock
        self.feedback = feedback
        self.ids = [r.id for r in config.scenario.robots]
        self.bus = bus or EventBus()
        self.kinematics = DiffDrive.from_config(config.robot)
        self.poses = FleetPoses(self.ids)
        self.perception = Perception(config, track=True)
        self.source: PoseSource = (
            CameraPoses(self.camera, self.perception, self.clock)
            if feedback == "camera"
            else TruthPoses(backend.truth_feed, self.clock)  # type: ignore[arg-type]
        )
        goals = {
            r.id: None if r.goal_xy_m is None else np.array(r.goal_xy_m, dtype=float)
            for r in config.scenario.robots
        }
        self.fleet = Fleet(self.ids, goals, self.bus)
        self.controller = (
            build_controller(config, len(self.ids), controller)
            if controller is None or isinstance(controller, str)
            else controller
        )
        self.safety = build_safety_filter(config, self.ids, safety)
        self.safety.holds.on_change = self._hold_changed
        self.routes = Routes(
            config,
            self.fleet,
            self.poses,
            self.controller,
            self.bus,
            seed=seed,
            planner_workers=planner_workers,
        )
        self.replanner = Replanner(config, self.fleet, self.poses, self.routes, self.safety, seed=seed)
        self.commands = CommandSurface(
            config, self.fleet, self.poses, self.routes, self.safety, self.radio, self.clock, self.bus
        )
        self.records = RunRecords()
        self.batteries: dict[int, BatteryReading] = {}
        self.iterations = 0
        self.started_s = 0.0
        self.camera_stopped = False
        self.stops: dict[int, StopOutcome] = {}
        """How each robot's stop went when the loop last ended (sent, resent, confirmed)."""
        self.ended_by = ""
        """How the last :meth:`run` ended: "finished" (every robot done, failed or idle) or
        "time ran out"; "" while it runs, or when it raised."""
        self._last_tick_s = np.full(len(self.ids), math.nan)
        self._returning = np.zeros(len(self.ids), bool)
        """Robots at their goal once, since pushed off it (making way for another), driving
        back to it: a robot that is done keeps its place."""
        self._next_tick_s: float | None = None
        self._predict_poses = config.timing.predict_poses
        predictor_needed = self._predict_poses or self.safety.on_predicted_poses
        self.predictor = PosePredictor(len(self.ids)) if predictor_needed else None
        self.timing = TimingLog()

    # ------------------------------------------------------------ set-up
    def survey(self, max_frames: int = 90) -> Survey:
        """Read frames until the table is calibrated and every robot seen; map it once."""
        result = survey(self.config, self.camera, self.perception, self.poses, max_frames)
        extra = self.safety.route_clearance_m
        if extra > 0:  # routes the filter lets robots follow
            result = dataclasses.replace(
                result, occupancy=result.occupancy.with_guard(result.occupancy.guard_m + extra)
            )
        self.routes.take_survey(result)
        self.safety.use_map(result.occupancy)
        return result

    # -------------------------------------------------------------- loop
    def tick(self) -> None:
        """One iteration: sense -> control -> safety -> actuate -> record."""
        sensing = self._sense()
        now = sensing.t_s
        self.iterations += 1
        gone = self.radio.lost()
        if gone is not None and self.lost is None:
            self._device_lost(now, "coordinator", gone)
        if now - self.poses.last_frame_s > self.config.safety.camera_timeout_s:
            self._camera_lost(now)
            self.bus.publish(Ticked(now, self.iterations, self.poses.poses.copy(), {}, sensing.frame))
            return
        self.camera_stopped = False
        seen = self.poses.seen(now, self.config.safety.pose_timeout_s)
        poses = filtered_poses = self.poses.poses
        if self.predictor is not None:
            predicted = self.predictor.predict(self.poses.measured, self.poses.last_seen_s, now)
            if self._predict_poses:
                poses[:] = predicted
            if self.safety.on_predicted_poses:
                filtered_poses = predicted
        self.timing.tick(now, self.poses.last_frame_s, self.poses.last_seen_s, seen)

        point, targets = self._advance(now)
        dt = np.where(np.isnan(self._last_tick_s), 1.0 / self.config.camera.fps, now - self._last_tick_s)
        self._last_tick_s[:] = now
        v, w, heading_error = self.controller.step(poses, targets, dt)
        running = self.fleet.running()
        driving = running | self._returning
        home = np.zeros(len(self.ids), bool)
        for k, rid in enumerate(self.ids):
            slot = self.fleet.slots[rid]
            if slot.state == RobotState.MANUAL and slot.manual is not None and now <= slot.manual[2]:
                v[k], w[k] = slot.manual[0], slot.manual[1]
            elif not driving[k]:
                v[k] = w[k] = 0.0
                home[k] = slot.state == RobotState.DONE

        unreachable = self.radio.unreachable()
        reachable = np.array([rid not in unreachable for rid in self.ids])
        v, w, holds = self.safety(
            filtered_poses, v, w, driving, now, seen=seen, reachable=reachable, yielding=home
        )
        if self.replanner.rejoins:
            self.replanner.rejoin(now, targets, running)
        self.replanner.step(now)

        left, right = self.kinematics.saturate(*self.kinematics.wheel_rpm(v, w))
        if self.predictor is not None:
            self.predictor.record(now, *self.kinematics.body_velocity(left, right))
        self.radio.send_wheels(
            [WheelCommand(rid, float(left[k]), float(right[k])) for k, rid in enumerate(self.ids)]
        )
        for reading in self.radio.poll().batteries:
            self.batteries[reading.robot_id] = reading
            self.bus.publish(BatteryRead(reading))

        rows = self._record(now, point, targets, heading_error, running, v, w, left, right, holds)
        self.bus.publish(Ticked(now, self.iterations, poses.copy(), rows, sensing.frame, sensing.observation))

    def _sense(self) -> Sensing:
        """The loop's pace: the pose source's (wait for the next poses), or the loop's own
        period (``timing.control_period_s``: take the poses that have come meanwhile)."""
        period = self.config.timing.control_period_s
        if period is None:
            return self.source.sense(self.poses)
        if self._next_tick_s is None:
            self._next_tick_s = self.clock.now()
        else:
            self._next_tick_s += period
            self.clock.sleep_until(self._next_tick_s)
        return self.source.poll(self.poses)

    def _device_lost(self, now: float, what: str, why: str) -> None:
        lost = self.commands.lost = DeviceLost(now - self.started_s, what, why)
        log.error("%s lost at %.2f s: %s; stopping every robot", what, lost.t_s, why)
        self.radio.stop_all()
        self.bus.publish(lost)

    def _camera_lost(self, now: float) -> None:
        if not self.camera_stopped:
            last = self.poses.last_frame_s
            if self.lost is None:  # which sends the stop
                why = f"no frame for {now - last:.2f} s (the last exposed at {last - self.started_s:.2f} s)"
                self._device_lost(now, "camera", why)
            else:
                self.radio.stop_all()
            self.camera_stopped = True
        for rid, slot in self.fleet.slots.items():
            if slot.state == RobotState.RUNNING:
                self.safety.impose(rid, HoldReason.CAMERA, now)

    def _advance(self, now: float) -> tuple[np.ndarray, np.ndarray]:
        """Move every running robot's target past reached waypoints; finish arrivals.
        Returns the control points and the targets (a robot with none targets itself)."""
        point = self.controller.control_point(self.poses.poses)
        if self.replanner.rejoins:
            caught = self.replanner.catch_up(point)
            if caught:
                self.controller.reset(np.array(caught))
        targets = point.copy()
        for k, rid in enumerate(self.ids):
            slot = self.fleet.slots[rid]
            if slot.state == RobotState.DONE and slot.progress is not None:
                targets[k] = self._keep_station(k, slot.progress, point[k])
                continue
            self._returning[k] = False
            if slot.state != RobotState.RUNNING or slot.progress is None:
                continue
            if slot.progress.advance(point[k]):
                self.controller.reset(np.array([k]))
            if slot.progress.on_last and slot.progress.arrived(point[k]):
                slot.finished_s = now - self.started_s
                self.fleet.move(rid, RobotState.DONE, now)
                self.safety.release(rid, now)
                self.bus.publish(RobotFinished(now, rid, True))
            targets[k] = slot.progress.target
        return point, targets

    def _keep_station(self, k: int, progress: RouteProgress, point: np.ndarray) -> np.ndarray:
        """The target of robot ``k``, done: its goal while it drives back there, having been
        pushed past twice the goal's tolerance off it; else where it is (it stands)."""
        off = progress.from_goal_m(point)
        if self._returning[k] and off <= progress.goal_tolerance_m:
            self._returning[k] = False
        elif not self._returning[k] and off > 2 * progress.goal_tolerance_m:
            self._returning[k] = True
            self.controller.reset(np.array([k]))
        return progress.goal if self._returning[k] else point

    def _record(
        self,
        now: float,
        point: np.ndarray,
        targets: np.ndarray,
        heading_error: np.ndarray,
        running: np.ndarray,
        v: np.ndarray,
        w: np.ndarray,
        left: np.ndarray,
        right: np.ndarray,
        holds: dict[int, Hold],
    ) -> dict[int, TickRow]:
        # Python floats for the rows, in one conversion per array
        poses = self.poses.poses.tolist()
        unwrapped = self.poses.unwrapped.tolist()
        bearing = (self.poses.poses[:, 2] + heading_error).tolist()
        error = np.where(running, heading_error, 0.0).tolist()
        target, vs, ws, lefts, rights = (
            targets.tolist(),
            v.tolist(),
            w.tolist(),
            left.tolist(),
            right.tolist(),
        )
        t = now - self.started_s
        rows = {}
        for k, rid in enumerate(self.ids):
            slot = self.fleet.slots[rid]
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
                self.fleet.shown(rid, holds),
                held.reason.name.lower() if held else "",
            )
            self.records.add(rid, row)
            rows[rid] = row
        return rows

    def _hold_changed(self, hold: Hold) -> None:
        self.bus.publish(HoldChanged(self.clock.now(), hold))

    # ------------------------------------------------------------- runs
    def run(self, duration_s: float, progress: Callable[[float], None] | None = None) -> MissionReport:
        """Loop until every robot is done, failed or idle, a device is lost, or ``duration_s``
        of backend time passes (:class:`~stack.runtime.loop.MissionLoop` with a run's ending).
        Every robot gets a stop however the loop ends."""
        from stack.runtime.loop import MissionLoop

        return MissionLoop(self).run(duration_s, progress)

    @property
    def lost(self) -> DeviceLost | None:
        """The device whose loss ended (or, for a loop driven tick by tick, stopped) the
        mission; the command surface keeps it, and refuses what the device took away."""
        return self.commands.lost

    def settle_heap(self) -> None:
        """Before the loop: what set-up made goes to the garbage collector's permanent
        generation (``gc.freeze``), so that a full collection no longer walks it. Over the
        twin's and the stack's 140,000 objects one took 50-100 ms, two or three ticks' gap,
        whenever it came; :meth:`close` gives them back. (No collection first: one costs as
        much as the gap it saves, and set-up leaves little garbage.)"""
        gc.freeze()

    def stop_robots(self) -> None:
        """Stop every robot and confirm it (:attr:`stops`); however the loop ends, or when
        it never began."""
        self.stops = stop_and_confirm(self.radio, self.clock)

    def view(self) -> MissionView:
        """What the mission is doing now, for a page or a dashboard (:mod:`stack.runtime.view`)."""
        return view_of(self)

    def snapshot(self, now_s: float | None = None) -> MissionSnapshot:
        """What the mission has done up to ``now_s`` (default: now), to read off the loop
        (:mod:`stack.runtime.snapshot`)."""
        return MissionSnapshot.of(self, now_s)

    def report(self, wall_s: float, now_s: float | None = None) -> MissionReport:
        """The figures up to ``now_s`` (default: now); ``wall_s``: the wall time they took."""
        return self.snapshot(now_s).report(wall_s)

    def close(self) -> None:
        self.commands.jobs.close()
        self.routes.close()
        gc.unfreeze()
