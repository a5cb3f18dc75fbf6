"""The fit's model of a table (:mod:`twin.fit`): the twin's own drive (:mod:`twin.physics`,
``twin/drive_kernel.py``) on its physics step, without the engine. Each command reaches its
robot as the replay delivers it (as sent, or as ticked); inside the dead band it does not
turn the wheel; the wheel follows its set-point through a first-order lag; the rim speed is
the wheel's times its factor; the body moves one step behind its wheels, on the arc of its
speeds. What is compared is the pose the run logged against the model's pose
``timing.pose_latency_s`` before the tick its frame arrived, over each robot's drive
(:meth:`run.run_logs.RobotLog.drive_rows`), as the replay compares.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from stack.kinematics import RPM_TO_RAD_S

if TYPE_CHECKING:
    from run.run_logs import RobotLog
    from stack.config.schema import ArenaConfig

HEADING_WEIGHT_M = 0.025
"""A heading error counts as a position error of this many metres per radian (half a wheel
base: the wheels' own displacement for that turn)."""


@dataclass(frozen=True)
class FitRun:
    """One run to fit to: its name (its folder), its robots' logs."""

    name: str
    logs: Sequence[RobotLog]


@dataclass
class Track:
    """One robot of one run, ready for the model."""

    run: str
    robot_id: int
    start: np.ndarray
    """(3,) the first pose seen."""
    steps: np.ndarray
    """(D,) the physics steps each delivery takes effect on."""
    rpm: np.ndarray
    """(D, 2) the wheel speeds delivered."""
    n_steps: int
    seen_s: np.ndarray
    """(K,) when each compared pose was true, less the pose latency (add it back: -latency)."""
    pose: np.ndarray
    """(K, 3) the poses compared, heading unwrapped."""


def run_tracks(config: ArenaConfig, run: FitRun, step_s: float) -> list[Track]:
    """Each robot of ``run`` with a drive, its deliveries on the physics steps they take effect on
    (as sent where the run logged its wheel frames, else as ticked: :func:`_paced`)."""
    out = []
    delay_s = config.radio.latency_s + config.radio.latency_jitter_s / 2
    paced = _paced(config, run.logs, step_s) if any(log.frames is None for log in run.logs) else {}
    for log in run.logs:
        rows = log.drive_rows()
        if rows.size == 0:
            continue
        if log.frames is not None:
            at_s, rpm = log.frames.t_s + delay_s, log.frames.wheel_rpm
            steps = np.floor(at_s / step_s + 1e-9).astype(int)
        else:
            at_s, rpm = paced[log.robot_id]
            steps = np.ceil(at_s / step_s - 1e-9).astype(int)
        n_steps = int(math.ceil(float(log.t_s[-1]) / step_s)) + 2
        keep = steps < n_steps
        out.append(
            Track(
                run=run.name,
                robot_id=log.robot_id,
                start=log.pose[0].astype(float),
                steps=np.maximum(steps[keep], 0),
                rpm=rpm[keep].astype(float),
                n_steps=n_steps,
                seen_s=log.appeared_s()[rows],
                pose=log.pose[rows].astype(float),
            )
        )
    return out


def _paced(
    config: ArenaConfig, logs: Sequence[RobotLog], step_s: float
) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """Each robot's commands as ticked, at their arrival through the twin's radio
    (:class:`twin.radio.SimulatedRadio`): every tick's frames one after another in the
    scenario's order of robots, ``frame_spacing_s`` apart, a frame still waiting for the air
    taking the next tick's command, each arriving ``latency_s`` plus half the jitter after
    it went on the air. Robot id -> (arrival times (F,), wheel speeds (F, 2))."""
    radio = config.radio
    order = {r.id: k for k, r in enumerate(config.scenario.robots)}
    logs = sorted(logs, key=lambda log: order.get(log.robot_id, len(order)))
    ticks = np.unique(np.concatenate([log.t_s for log in logs]))
    rows = [np.searchsorted(log.t_s, ticks) for log in logs]
    sent: dict[int, list[list[Any]]] = {log.robot_id: [] for log in logs}
    line_free_s = 0.0
    for j, tick_s in enumerate(ticks):
        # the twin's radio sends on the physics step the tick falls on
        now = math.ceil(float(tick_s) / step_s - 1e-6) * step_s
        for log, r in zip(logs, rows, strict=True):
            if r[j] >= len(log.t_s) or log.t_s[r[j]] != tick_s:
                continue
            frames = sent[log.robot_id]
            command = log.wheel_rpm[r[j]]
            if frames and frames[-1][0] > now:
                frames[-1][1] = command
                continue
            start_s = max(now, line_free_s)
            line_free_s = start_s + radio.frame_spacing_s
            frames.append([start_s, command])
    delay_s = radio.latency_s + radio.latency_jitter_s / 2
    return {
        rid: (np.array([f[0] for f in frames]) + delay_s, np.array([f[1] for f in frames]).reshape(-1, 2))
        for rid, frames in sent.items()
    }


def model_poses(
    track: Track,
    rims: np.ndarray,
    lag_s: float,
    dead_band_rpm: float,
    latency_s: float,
    step_s: float,
    geometry: tuple[float, float, float],
) -> np.ndarray:
    """(K, 3) the model's pose at each compared pose's time less ``latency_s``."""
    from scipy.signal import lfilter

    radius_m, base_m, limit_rpm = geometry
    commands = np.where(np.abs(track.rpm) < dead_band_rpm, 0.0, np.clip(track.rpm, -limit_rpm, limit_rpm))
    target = np.zeros((track.n_steps, 2))
    # the last delivery on a step wins; each holds until the next
    index = np.full(track.n_steps, -1)
    index[track.steps] = np.arange(len(track.steps))
    index = np.maximum.accumulate(index)
    held = index >= 0
    target[held] = commands[index[held]]
    if lag_s > 1e-6:
        a = 1.0 - math.exp(-step_s / lag_s)
        wheels = lfilter([a], [1.0, -(1.0 - a)], target, axis=0)
    else:
        wheels = target
    rim = wheels * rims * (RPM_TO_RAD_S * radius_m)
    v = (rim[:, 0] + rim[:, 1]) / 2
    w = (rim[:, 1] - rim[:, 0]) / base_m
    # the body moves one step behind its wheels: over step k, at the speeds of step k - 1
    v = np.r_[0.0, v[:-1]]
    w = np.r_[0.0, w[:-1]]
    heading = track.start[2] + np.r_[0.0, np.cumsum(w * step_s)]
    mid = heading[:-1] + w * step_s / 2
    x = track.start[0] + np.r_[0.0, np.cumsum(v * np.cos(mid) * step_s)]
    y = track.start[1] + np.r_[0.0, np.cumsum(v * np.sin(mid) * step_s)]
    times = np.arange(track.n_steps + 1) * step_s
    at = np.clip(track.seen_s - latency_s, 0.0, None)
    return np.column_stack([np.interp(at, times, x), np.interp(at, times, y), np.interp(at, times, heading)])


def misfit(model: np.ndarray, seen: np.ndarray) -> np.ndarray:
    """The residuals: position [m] and heading (weighted, :data:`HEADING_WEIGHT_M`) off."""
    off = model - seen
    heading = (off[:, 2] + math.pi) % (2 * math.pi) - math.pi
    return np.concatenate([off[:, 0], off[:, 1], HEADING_WEIGHT_M * heading])
