"""A run replayed open loop on the twin: how far the twin's robots go from the run's when they
are given the same wheel commands, at the same times (``arena twin replay``).

Each robot starts at rest at the first pose its log saw. Nothing closes the loop: the twin's
poses are never fed back, so the figures measure the twin's drive model (wheels, motors, lag,
slip) and its timing against the table's. The commands go in one of two ways:

- **as sent** (a table run, whose folder has the radio's ``wheel_frames.csv``,
  :mod:`run.wheel_frames`): each wheel frame a robot's module acknowledged reaches the twin's
  robot ``radio.latency_s`` plus half ``radio.latency_jitter_s`` after the radio handed it to
  the coordinator, on the physics step it falls in. A tick's logged time is taken before
  perception, and a wish can wait for the round of frames before it or be replaced by a
  newer one: replayed at its tick, the wheels of the hidden table's run were 0.8-8.8 mm off;
  as sent, within 2 mm;
- **as ticked** (a twin run, or a run without the radio's log): every tick of the run, the
  wheel commands the stack sent then go out through the twin's radio, as the mission sent
  them (all robots of the tick in one round, paced and late as the radio is), on the physics
  step at or after the tick's time: a twin run replays so to its own poses.

What the run logged of a robot at a tick is the pose of the newest frame the stack had
then: taken ``timing.pose_latency_s`` before it arrived. A logged pose first appears at the
tick its frame arrived; the twin's pose it is compared with is the twin's true pose at that
tick less the replay's ``timing.pose_latency_s`` (interpolated between physics steps), so
a profile's pose latency is part of what the replay tests.

A robot's drive is its ticks from its first wheel command that is not zero to its last one,
and :data:`SETTLE_S` after (its wheels' lag and its poses' age still move what is seen);
the errors are over the drive alone, not over the robot standing at its goal.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from run.run_logs import RobotLog
from stack.config.schema import ArenaConfig
from stack.geometry import wrap_angle
from stack.messages import WheelCommand

if TYPE_CHECKING:
    from twin.backend import TwinBackend

LOGGED_DIGITS = 6
"""Significant digits of a run's CSVs (``run.results``): a tick's time is known to half a unit
of its last digit, and the physics step it fell on is the one within that of it."""


@dataclass(frozen=True)
class RobotReplay:
    robot_id: int
    drive_s: tuple[float, float] | None
    """The drive's first and last tick [s since the run started] (None: it never moved)."""
    samples: int
    """Ticks of the drive compared."""
    position_rmse_mm: float | None
    heading_rmse_deg: float | None
    max_position_error_mm: float | None
    final_position_error_mm: float | None
    """At the drive's last tick."""
    twin_pose: np.ndarray
    """(T, 3) the twin's pose compared with each row of the log (the whole log, not only
    the drive)."""

    def as_json(self) -> dict[str, Any]:
        return {
            "drive_s": None if self.drive_s is None else [round(t, 4) for t in self.drive_s],
            "samples": self.samples,
            "open_loop_position_rmse_mm": _rounded(self.position_rmse_mm),
            "open_loop_heading_rmse_deg": _rounded(self.heading_rmse_deg),
            "max_position_error_mm": _rounded(self.max_position_error_mm),
            "final_position_error_mm": _rounded(self.final_position_error_mm),
        }


@dataclass(frozen=True)
class ReplayResult:
    robots: dict[int, RobotReplay]
    position_rmse_mm: float | None
    """Over every robot's drive, pooled."""
    heading_rmse_deg: float | None
    sim_s: float
    """Twin time the replay ran [s]."""
    wall_s: float
    """Wall time it took [s]."""

    def as_json(self) -> dict[str, Any]:
        return {
            "open_loop_position_rmse_mm": _rounded(self.position_rmse_mm),
            "open_loop_heading_rmse_deg": _rounded(self.heading_rmse_deg),
            "sim_s": round(self.sim_s, 3),
            "wall_s": round(self.wall_s, 3),
            "robots": {str(rid): r.as_json() for rid, r in sorted(self.robots.items())},
        }


def replay_open_loop(config: ArenaConfig, logs: Sequence[RobotLog], *, seed: int = 0) -> ReplayResult:
    """Replay ``logs`` on a twin of ``config`` (the scenario with the profile under test laid
    over it) built from ``seed`` (the run's, so that a twin whose robots are drawn draws the
    same fleet). A robot of the config with no log stands where the scenario puts it; a log
    of a robot the config does not have is refused."""
    from twin.backend import TwinBackend

    wall = time.perf_counter()
    if not logs:
        raise ValueError("no robot logs to replay")
    backend = TwinBackend(config, seed=seed)
    world = backend.world
    known = {int(i) for i in world.ids}
    strangers = sorted({log.robot_id for log in logs} - known)
    if strangers:
        raise ValueError(
            f"robots {strangers} are in the run but not in scenario {config.scenario.name!r} "
            f"(its robots: {sorted(known)})"
        )
    order = {int(rid): k for k, rid in enumerate(world.ids)}
    logs = sorted(logs, key=lambda log: order[log.robot_id])
    for log in logs:
        x, y, heading = log.pose[0]
        world.place(log.robot_id, float(x), float(y), float(heading))

    latency_s = config.timing.pose_latency_s
    end_s = max(float(log.t_s[-1]) for log in logs)
    sent = [log.frames is not None for log in logs]
    if any(sent) and not all(sent):
        raise ValueError(
            f"robots {[log.robot_id for log in logs if log.frames is None]} have no wheel frames, the "
            "others have: replay every robot as sent or every robot as ticked"
        )
    schedule = _as_sent(config, logs, world.step_s) if all(sent) else _as_ticked(logs, world.step_s)
    times, poses = _drive(backend, schedule, end_s)
    robots = {}
    for log in logs:
        k = order[log.robot_id]
        seen_s = np.clip(log.appeared_s() - latency_s, 0.0, None)
        twin_pose = _pose_at(times, poses[:, k], seen_s)
        robots[log.robot_id] = _compare(log, twin_pose)
    driven = [r for r in robots.values() if r.samples]
    return ReplayResult(
        robots=robots,
        position_rmse_mm=_pooled(driven, [r.position_rmse_mm for r in driven]),
        heading_rmse_deg=_pooled(driven, [r.heading_rmse_deg for r in driven]),
        sim_s=world.time_s,
        wall_s=time.perf_counter() - wall,
    )


@dataclass(frozen=True)
class _Delivery:
    step: int
    """The physics step it takes effect on."""
    commands: list[WheelCommand]
    by_radio: bool
    """Through the twin's radio (paced and late as it is), else straight to the robots."""


def _as_ticked(logs: Sequence[RobotLog], step_s: float) -> list[_Delivery]:
    """Each tick's commands, through the twin's radio on the step at or after the tick."""
    ticks = np.unique(np.concatenate([log.t_s for log in logs]))
    rows = [np.searchsorted(log.t_s, ticks) for log in logs]
    out = []
    for j, tick_s in enumerate(ticks):
        commands = [
            WheelCommand(log.robot_id, float(log.wheel_rpm[r[j], 0]), float(log.wheel_rpm[r[j], 1]))
            for log, r in zip(logs, rows, strict=True)
            if r[j] < len(log.t_s) and log.t_s[r[j]] == tick_s
        ]
        step = math.ceil((float(tick_s) - _logged_precision_s(float(tick_s))) / step_s - 1e-9)
        out.append(_Delivery(max(step, 0), commands, by_radio=True))
    return out


def _as_sent(config: ArenaConfig, logs: Sequence[RobotLog], step_s: float) -> list[_Delivery]:
    """Each acknowledged frame, at its robot on the step it arrives in: the radio's
    ``latency_s`` plus half its jitter after it was handed to the coordinator."""
    delay_s = config.radio.latency_s + config.radio.latency_jitter_s / 2
    out = []
    for log in logs:
        assert log.frames is not None
        for t_s, (left, right) in zip(log.frames.t_s, log.frames.wheel_rpm, strict=True):
            step = math.floor((float(t_s) + delay_s) / step_s + 1e-9)
            out.append(
                _Delivery(max(step, 0), [WheelCommand(log.robot_id, float(left), float(right))], False)
            )
    out.sort(key=lambda d: d.step)
    return out


def _drive(
    backend: TwinBackend, schedule: Sequence[_Delivery], end_s: float
) -> tuple[np.ndarray, np.ndarray]:
    """Deliver each of ``schedule`` on its step, stepping the physics one step at a time to
    ``end_s``; returns every step's time (S,) and every robot's true pose (S, N, 3), headings
    unwrapped along the way."""
    world = backend.world
    steps = math.ceil(end_s / world.step_s + 1e-9) + 1
    times = np.empty(steps + 1)
    poses = np.empty((steps + 1, world.n_robots, 3))
    count = 0

    def record() -> None:
        nonlocal count
        times[count] = world.time_s
        poses[count] = world.state()[:, :3]
        count += 1

    record()
    for delivery in schedule:
        if delivery.step > steps:
            break
        while world.steps < delivery.step:
            backend.advance_to(world.time_s + world.step_s)
            record()
        if delivery.by_radio:
            backend.radio.send_wheels(delivery.commands)
        else:
            for c in delivery.commands:
                world.command_wheels(c.robot_id, c.left_rpm, c.right_rpm)
    while count <= steps and world.time_s < end_s + world.step_s:
        backend.advance_to(world.time_s + world.step_s)
        record()
    poses = poses[:count]
    poses[:, :, 2] = np.unwrap(poses[:, :, 2], axis=0)
    return times[:count], poses


def _logged_precision_s(t_s: float) -> float:
    """Half a unit of the last digit a CSV gives of ``t_s`` (at least a nanosecond)."""
    if t_s <= 0:
        return 1e-9
    return max(0.5 * 10 ** (math.floor(math.log10(t_s)) - LOGGED_DIGITS + 1), 1e-9)


def _pose_at(times: np.ndarray, track: np.ndarray, at_s: np.ndarray) -> np.ndarray:
    """(K, 3) one robot's pose at ``at_s``, linear between physics steps, heading wrapped."""
    out = np.column_stack([np.interp(at_s, times, track[:, c]) for c in range(3)])
    out[:, 2] = wrap_angle(out[:, 2])
    return out


def _compare(log: RobotLog, twin_pose: np.ndarray) -> RobotReplay:
    rows = log.drive_rows()
    if rows.size == 0:
        return RobotReplay(log.robot_id, None, 0, None, None, None, None, twin_pose)
    off_mm = np.hypot(*(twin_pose[rows, :2] - log.pose[rows, :2]).T) * 1e3
    off_deg = np.degrees(wrap_angle(twin_pose[rows, 2] - log.pose[rows, 2]))
    return RobotReplay(
        robot_id=log.robot_id,
        drive_s=(float(log.t_s[rows[0]]), float(log.t_s[rows[-1]])),
        samples=int(rows.size),
        position_rmse_mm=_rms(off_mm),
        heading_rmse_deg=_rms(off_deg),
        max_position_error_mm=float(off_mm.max()),
        final_position_error_mm=float(off_mm[-1]),
        twin_pose=twin_pose,
    )


def _pooled(robots: Sequence[RobotReplay], rmse: Sequence[float | None]) -> float | None:
    """The RMS over every robot's samples, from each robot's RMS and its number of samples."""
    if not robots:
        return None
    squares = sum(r.samples * (e or 0.0) ** 2 for r, e in zip(robots, rmse, strict=True))
    return math.sqrt(squares / sum(r.samples for r in robots))


def _rms(values: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(values))))


def _rounded(value: float | None) -> float | None:
    return None if value is None else round(value, 4)
