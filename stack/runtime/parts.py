"""What a mission is made of, built once from the config's registry names and the backend:
the parts its tick's stages share, and the view and the snapshot read.

:class:`~stack.runtime.poses.FleetPoses` (what the stack knows of where the robots are),
:class:`~stack.runtime.fleet.Fleet` (their states), :class:`~stack.runtime.routes.Routes`
(map, planning, installing routes), :class:`~stack.runtime.replanner.Replanner`,
:class:`~stack.runtime.commands.CommandSurface`, :class:`~stack.runtime.records.RunRecords`,
the controller and the safety filter, each with one job. Nothing outside the runtime holds
them: a caller has the mission's commands, events, view and snapshot.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from stack.config.schema import ArenaConfig
from stack.control.base import Steering
from stack.control.registry import build_controller
from stack.kinematics import DiffDrive
from stack.messages import BatteryReading
from stack.perception.pipeline import Perception
from stack.runtime.actuation import Actuation
from stack.runtime.backend import Backend
from stack.runtime.commands import CommandSurface
from stack.runtime.events import EventBus
from stack.runtime.fleet import Fleet
from stack.runtime.pose_source import FEEDBACKS, CameraPoses, PoseSource, TruthPoses
from stack.runtime.poses import FleetPoses
from stack.runtime.records import RunRecords
from stack.runtime.replanner import Replanner
from stack.runtime.routes import Routes
from stack.runtime.run_clock import RunClock
from stack.runtime.stopping import StopOutcome
from stack.runtime.timing_log import TimingLog
from stack.safety.base import SafetyFilter
from stack.safety.registry import build_safety_filter


@dataclass(eq=False, kw_only=True)
class MissionParts:
    config: ArenaConfig
    ids: list[int]
    feedback: str
    backend: Backend
    clock: RunClock
    bus: EventBus
    perception: Perception
    source: PoseSource
    poses: FleetPoses
    fleet: Fleet
    controller: Steering
    safety: SafetyFilter
    actuation: Actuation
    routes: Routes
    replanner: Replanner
    commands: CommandSurface
    records: RunRecords = field(default_factory=RunRecords)
    timing: TimingLog = field(default_factory=TimingLog)
    batteries: dict[int, BatteryReading] = field(default_factory=dict)
    """The last battery reading of each robot that has answered."""
    stops: dict[int, StopOutcome] = field(default_factory=dict)
    """How each robot's stop went when the loop last ended (sent, resent, confirmed)."""
    iterations: int = 0


def build_parts(
    config: ArenaConfig,
    backend: Backend,
    *,
    feedback: str = "camera",
    controller: str | Steering | None = None,
    safety: str | None = None,
    seed: int = 0,
    planner_workers: int | None = None,
    bus: EventBus | None = None,
) -> MissionParts:
    """The parts of a mission on ``backend`` (see :class:`~stack.runtime.mission.Mission`)."""
    if feedback not in FEEDBACKS:
        raise ValueError(f"feedback must be one of {FEEDBACKS}, got {feedback!r}")
    if feedback == "truth" and backend.truth_feed is None:
        raise ValueError(f"the {backend.name} backend has no ground truth: use camera feedback")
    ids = [r.id for r in config.scenario.robots]
    bus = bus or EventBus()
    clock = RunClock(backend.clock, simulated=backend.simulated_clock)
    poses = FleetPoses(ids)
    perception = Perception(config, track=True)
    source: PoseSource = (
        CameraPoses(backend.camera, perception, backend.clock)
        if feedback == "camera"
        else TruthPoses(backend.truth_feed, backend.clock)  # type: ignore[arg-type]
    )
    goals = {
        r.id: None if r.goal_xy_m is None else np.array(r.goal_xy_m, dtype=float)
        for r in config.scenario.robots
    }
    fleet = Fleet(ids, goals, bus)
    steering = (
        build_controller(config, len(ids), controller)
        if controller is None or isinstance(controller, str)
        else controller
    )
    safety_filter = build_safety_filter(config, ids, safety)
    routes = Routes(config, fleet, poses, steering, bus, seed=seed, planner_workers=planner_workers)
    follows_routes = getattr(steering, "follows_routes", True)
    replanner = Replanner(
        config, fleet, poses, routes, safety_filter, seed=seed, follows_routes=follows_routes
    )
    commands = CommandSurface(config, fleet, poses, routes, safety_filter, backend.radio, backend.clock, bus)
    return MissionParts(
        config=config,
        ids=ids,
        feedback=feedback,
        backend=backend,
        clock=clock,
        bus=bus,
        perception=perception,
        source=source,
        poses=poses,
        fleet=fleet,
        controller=steering,
        safety=safety_filter,
        actuation=Actuation(DiffDrive.from_config(config.robot), safety_filter),
        routes=routes,
        replanner=replanner,
        commands=commands,
    )
