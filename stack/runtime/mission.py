"""The mission: one loop for all robots, the same on the twin and on the table.

Each tick runs its stages, each a module of one job: sense (the pose source reads a frame
and perceives, or takes the truth), the devices (:mod:`~stack.runtime.device_watch`: a lost
coordinator or a silent camera stops the robots), the targets
(:mod:`~stack.runtime.targets`), control (every running robot's controller towards its
target), the operator's manual drive (:mod:`~stack.runtime.manual_drive`), safety and the
wheels (:mod:`~stack.runtime.actuation`, the step the environments take too), replanning,
the radio, and the record (:mod:`~stack.runtime.tick_record`). Between ticks the operator's
queued commands run.

A mission shows its commands (:attr:`Mission.commands`), its events (:attr:`Mission.bus`),
a read-only view of what it does now (:meth:`Mission.view`) and a snapshot of what it has
done (:meth:`Mission.snapshot`); its parts (:mod:`~stack.runtime.parts`) are its own. The
loop (:mod:`stack.runtime.loop`) ticks it and owns the run's state (its
:class:`~stack.runtime.run_clock.RunClock`); on every way out of the loop (the end, an
exception, Ctrl-C) every robot is sent a stop.
"""

from __future__ import annotations

import dataclasses
import gc
import math
from collections.abc import Callable

import numpy as np

from stack.config.schema import ArenaConfig
from stack.control.base import Steering
from stack.messages import WheelCommand
from stack.runtime.backend import Backend
from stack.runtime.commands import CommandSurface
from stack.runtime.device_watch import DeviceWatch
from stack.runtime.events import BatteryRead, DeviceLost, EventBus, HoldChanged, RobotFinished, Ticked
from stack.runtime.fleet import RobotState
from stack.runtime.loop import MissionLoop
from stack.runtime.manual_drive import blend_manual
from stack.runtime.parts import build_parts
from stack.runtime.pose_source import Sensing
from stack.runtime.pose_views import PoseViews
from stack.runtime.report import MissionReport
from stack.runtime.run_clock import RunClock
from stack.runtime.snapshot import MissionSnapshot
from stack.runtime.stopping import stop_and_confirm
from stack.runtime.survey import Survey, survey
from stack.runtime.targets import Targets
from stack.runtime.tick_record import record_tick
from stack.runtime.view import MissionView, view_of
from stack.safety.holds import Hold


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
        built elsewhere: a lab program's pilot; one with ``follows_routes = False`` finds its
        own way, and is not re-routed when pushed off it)."""
        parts = self._parts = build_parts(
            config,
            backend,
            feedback=feedback,
            controller=controller,
            safety=safety,
            seed=seed,
            planner_workers=planner_workers,
            bus=bus,
        )
        self.config = config
        """What the mission was made from."""
        self.ids = list(parts.ids)
        """The robots' ids, in the fleet's order."""
        self.bus = parts.bus
        """Its events, for any number of listeners."""
        self.commands: CommandSurface = parts.commands
        """What an operator may ask; refusals say why."""
        self.clock: RunClock = parts.clock
        """The backend's clock and the run's start and end on it (the loop's to write)."""
        parts.safety.holds.on_change = self._hold_changed
        self._devices = DeviceWatch(parts)
        self._targets = Targets(parts)
        self._last_tick_s = np.full(len(parts.ids), math.nan)
        self._next_tick_s: float | None = None
        self._pose_views = PoseViews(config, parts.ids, filter_predicts=parts.safety.on_predicted_poses)

    # ------------------------------------------------------------ set-up
    def survey(self, max_frames: int = 90) -> Survey:
        """Read frames until the table is calibrated and every robot seen; map it once."""
        parts = self._parts
        result = survey(parts.config, parts.backend.camera, parts.perception, parts.poses, max_frames)
        extra = parts.safety.route_clearance_m
        if extra > 0:  # routes the filter lets robots follow
            result = dataclasses.replace(
                result, occupancy=result.occupancy.with_guard(result.occupancy.guard_m + extra)
            )
        parts.routes.take_survey(result)
        parts.safety.use_map(result.occupancy)
        return result

    # -------------------------------------------------------------- tick
    def tick(self) -> None:
        """One iteration: sense -> devices -> targets -> control -> manual drive -> safety and
        wheels -> replanning -> radio -> record."""
        parts = self._parts
        known, fleet, radio = parts.poses, parts.fleet, parts.backend.radio
        sensing = self._sense()
        now = sensing.t_s
        parts.iterations += 1
        if not self._devices.check(now):
            parts.bus.publish(Ticked(now, parts.iterations, known.poses.copy(), {}, sensing.frame))
            return
        seen = known.seen(now, parts.config.safety.pose_timeout_s)
        poses, filtered_poses, steered_poses = self._pose_views.take(known, now)
        parts.timing.tick(now, known.last_frame_s, known.last_seen_s, seen)

        point, targets = self._targets.advance(now)
        dt = np.where(np.isnan(self._last_tick_s), 1.0 / parts.config.camera.fps, now - self._last_tick_s)
        self._last_tick_s[:] = now
        v, w, heading_error = parts.controller.step(steered_poses, targets, dt)
        running = fleet.running()
        driving = running | self._targets.returning
        home = blend_manual(fleet, v, w, driving, now)

        unreachable = radio.unreachable()
        reachable = np.array([rid not in unreachable for rid in parts.ids])
        step = parts.actuation(
            filtered_poses, v, w, driving, now, seen=seen, reachable=reachable, yielding=home
        )
        replanner = parts.replanner
        if replanner.rejoins:
            replanner.rejoin(now, targets, running)
        replanner.step(now)

        left, right = step.left_rpm, step.right_rpm
        self._pose_views.commanded(now, *parts.actuation.drive.body_velocity(left, right))
        seqs = radio.send_wheels(
            [WheelCommand(rid, float(left[k]), float(right[k])) for k, rid in enumerate(parts.ids)]
        )
        report = radio.poll()
        self._pose_views.radio_said(now, parts.ids, seqs, report.statuses)
        for reading in report.batteries:
            parts.batteries[reading.robot_id] = reading
            parts.bus.publish(BatteryRead(reading))

        rows = record_tick(parts, now, point, targets, heading_error, running, step)
        parts.bus.publish(
            Ticked(now, parts.iterations, poses.copy(), rows, sensing.frame, sensing.observation)
        )

    def _sense(self) -> Sensing:
        """The loop's pace: the pose source's (wait for the next poses), or the loop's own
        period (``timing.control_period_s``: take the poses that have come meanwhile)."""
        parts = self._parts
        period = parts.config.timing.control_period_s
        if period is None:
            return parts.source.sense(parts.poses)
        if self._next_tick_s is None:
            self._next_tick_s = parts.clock.now()
        else:
            self._next_tick_s += period
            parts.clock.sleep_until(self._next_tick_s)
        return parts.source.poll(parts.poses)

    def _hold_changed(self, hold: Hold) -> None:
        self.bus.publish(HoldChanged(self.clock.now(), hold))

    # ------------------------------------------------ what the loop asks
    def settled(self) -> bool:
        """Nothing left to drive: every robot is done, failed or idle."""
        return self._parts.fleet.settled()

    @property
    def lost(self) -> DeviceLost | None:
        """The device whose loss ended (or, for a loop driven tick by tick, stopped) the
        mission; the command surface keeps it, and refuses what the device took away."""
        return self._parts.commands.lost

    def stop_robots(self) -> None:
        """Stop every robot and confirm it (the snapshot's ``stops``); however the loop ends,
        or when it never began."""
        parts = self._parts
        parts.stops = stop_and_confirm(parts.backend.radio, parts.clock)

    def wind_up(self, now: float, why: str | None) -> None:
        """The loop has ended at ``now``: the filter closes its holds; ``why`` (None when the
        loop raised) fails every robot still moving, saying so."""
        parts = self._parts
        parts.safety.end(now)
        if why is None:
            return
        for rid, slot in parts.fleet.slots.items():
            if slot.state in (RobotState.RUNNING, RobotState.MANUAL):
                parts.fleet.move(rid, RobotState.FAILED, now, why)
                parts.bus.publish(RobotFinished(now, rid, False, slot.reason))

    def settle_heap(self) -> None:
        """Before the loop: what set-up made goes to the garbage collector's permanent
        generation (``gc.freeze``), so that a full collection no longer walks it. Over the
        twin's and the stack's 140,000 objects one took 50-100 ms, two or three ticks' gap,
        whenever it came; :meth:`close` gives them back. (No collection first: one costs as
        much as the gap it saves, and set-up leaves little garbage.)"""
        gc.freeze()

    # ------------------------------------------------------------- runs
    def run(self, duration_s: float, progress: Callable[[float], None] | None = None) -> MissionReport:
        """Loop until every robot is done, failed or idle, a device is lost, or ``duration_s``
        of backend time passes (:class:`~stack.runtime.loop.MissionLoop` with a run's ending).
        Every robot gets a stop however the loop ends."""
        return MissionLoop(self).run(duration_s, progress)

    def view(self) -> MissionView:
        """What the mission is doing now, for a page or a dashboard (:mod:`stack.runtime.view`)."""
        return view_of(self._parts)

    def snapshot(self, now_s: float | None = None) -> MissionSnapshot:
        """What the mission has done up to ``now_s`` (default: now), to read off the loop
        (:mod:`stack.runtime.snapshot`)."""
        return MissionSnapshot.of(self._parts, now_s)

    def report(self, wall_s: float, now_s: float | None = None) -> MissionReport:
        """The figures up to ``now_s`` (default: now); ``wall_s``: the wall time they took."""
        return self.snapshot(now_s).report(wall_s)

    def close(self) -> None:
        self.commands.jobs.close()
        self._parts.routes.close()
        gc.unfreeze()
