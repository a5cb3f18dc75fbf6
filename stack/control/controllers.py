"""The two controllers, as fleet-wide functions from poses and targets to (v, w).

Both work on (N, ...) arrays for the whole fleet at once and keep their
memory in small state objects, so one instance serves any number of robots.

Heading PID (the reference system's): turn in place towards the target until
the heading error is inside the tolerance, then drive at a constant speed
while the PID keeps correcting the heading; a new waypoint whose bearing is
outside the tolerance makes the robot turn in place again. A discrete PID on
the wrapped heading error with the measured sample time, the integral clamped
(anti-windup).

Inverse kinematics on the offset point A, a metres ahead of the axle:
[v, w] = J(phi)^-1 K [xr - xA, yr - yA], J = [[cos, -a sin], [sin, a cos]],
K = k I.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from stack.config.schema import ControlConfig
from stack.geometry import wrap_angle


@dataclass
class PIDState:
    integral: np.ndarray
    previous_error: np.ndarray
    turning: np.ndarray
    """True while the robot turns in place towards its target."""
    fresh: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    """True on a robot's first tick towards a new target (no derivative yet)."""

    @classmethod
    def zeros(cls, n: int) -> PIDState:
        return cls(np.zeros(n), np.zeros(n), np.ones(n, bool), np.ones(n, bool))

    def reset(self, which: np.ndarray) -> None:
        """Forget the integral and derivative of these robots (a new target or a stop)."""
        self.integral[which] = 0.0
        self.previous_error[which] = 0.0
        self.turning[which] = True
        self.fresh[which] = True


@dataclass(frozen=True, kw_only=True)
class HeadingPID:
    kp: float
    ki: float
    kd: float
    integral_limit: float
    tolerance_rad: float
    speed_m_s: float

    @classmethod
    def from_config(cls, config: ControlConfig) -> HeadingPID:
        return cls(
            kp=config.heading_kp,
            ki=config.heading_ki,
            kd=config.heading_kd,
            integral_limit=config.integral_limit,
            tolerance_rad=np.radians(config.heading_tolerance_deg),
            speed_m_s=config.linear_speed_m_s,
        )

    def control_point(self, poses: np.ndarray) -> np.ndarray:
        """The point that follows the route: the axle centre."""
        return poses[:, :2]

    def __call__(
        self, poses: np.ndarray, targets: np.ndarray, dt_s: np.ndarray, state: PIDState
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(v [m/s], w [rad/s], heading error [rad]) for (N, 3) poses and (N, 2) targets."""
        bearing = np.arctan2(targets[:, 1] - poses[:, 1], targets[:, 0] - poses[:, 0])
        error = wrap_angle(bearing - poses[:, 2])
        dt = np.maximum(dt_s, 1e-6)
        if self.ki > 0:
            state.integral += error * dt
            limit = self.integral_limit / self.ki
            np.clip(state.integral, -limit, limit, out=state.integral)
        derivative = np.where(state.fresh, 0.0, wrap_angle(error - state.previous_error) / dt)
        w = self.kp * error + self.ki * state.integral + self.kd * derivative
        state.previous_error[:] = error
        state.fresh[:] = False
        magnitude = np.abs(error)
        # turn in place until inside the tolerance; drive again and keep correcting;
        # fall back to turning only if the error grows well past it
        state.turning[:] = np.where(
            state.turning, magnitude > self.tolerance_rad, magnitude > 3 * self.tolerance_rad
        )
        v = np.where(state.turning, 0.0, self.speed_m_s)
        return v, w, error


@dataclass(frozen=True, kw_only=True)
class InverseKinematics:
    gain: float
    offset_m: float

    @classmethod
    def from_config(cls, config: ControlConfig, offset_m: float) -> InverseKinematics:
        return cls(gain=config.ik_gain, offset_m=offset_m)

    def control_point(self, poses: np.ndarray) -> np.ndarray:
        """The offset point A that follows the route."""
        c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
        return poses[:, :2] + self.offset_m * np.column_stack([c, s])

    def __call__(
        self, poses: np.ndarray, targets: np.ndarray, dt_s: np.ndarray, state: PIDState | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
        point = poses[:, :2] + self.offset_m * np.column_stack([c, s])
        ex, ey = (targets - point).T
        v = self.gain * (c * ex + s * ey)
        w = self.gain * (-s * ex + c * ey) / self.offset_m
        bearing = np.arctan2(targets[:, 1] - poses[:, 1], targets[:, 0] - poses[:, 0])
        return v, w, wrap_angle(bearing - poses[:, 2])


def make_controller(
    config: ControlConfig, offset_m: float, kind: str | None = None
) -> HeadingPID | InverseKinematics:
    """The controller named in config (or ``kind``), its gains checked by the config model."""
    kind = kind or config.controller
    if kind == "pid":
        return HeadingPID.from_config(config)
    if kind == "ik":
        return InverseKinematics.from_config(config, offset_m)
    raise ValueError(f"unknown controller {kind!r}: expected 'pid' or 'ik'")
