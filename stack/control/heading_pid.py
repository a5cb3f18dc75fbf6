"""The reference system's heading PID, for the whole fleet.

Turn in place towards the target until the heading error is inside the
tolerance, then drive at a constant speed while the PID keeps correcting the
heading; a new waypoint whose bearing is outside the tolerance makes the
robot turn in place again. A discrete PID on the wrapped heading error with
the measured sample time, the integral clamped (anti-windup).
"""

from __future__ import annotations

import math
from typing import Annotated

import numpy as np
from pydantic import Field

from stack.config.schema import ArenaConfig, PluginSettings
from stack.geometry import wrap_angle


class PIDSettings(PluginSettings):
    """The reference system's heading PID, in SI units (the table `[control.pid]`)."""

    heading_kp: Annotated[float, Field(ge=0)] = 7.448
    """Turn rate per heading error [(rad/s)/rad]. The reference's Kp 0.13 took the error in
    degrees and gave a turn rate in rad/s: 0.13 x 180/pi = 7.448 here."""
    heading_ki: Annotated[float, Field(ge=0)] = 0.0
    """[(rad/s)/(rad s)]; the reference's 0.001 per degree-second is 0.0573."""
    heading_kd: Annotated[float, Field(ge=0)] = 0.0
    """[(rad/s)/(rad/s)]"""
    integral_limit: Annotated[float, Field(gt=0)] = 0.5
    """Anti-windup clamp of the integral term's contribution [rad/s]."""
    heading_tolerance_deg: Annotated[float, Field(gt=0)] = 5.0
    """Turn in place until the heading error is inside this, then drive."""
    linear_speed_m_s: Annotated[float, Field(gt=0, le=1)] = 0.008
    """The constant driving speed (the reference tried 4, 8 and 16 mm/s)."""


class HeadingPID:
    name = "pid"
    settings_model = PIDSettings

    def __init__(
        self,
        *,
        kp: float,
        ki: float,
        kd: float,
        integral_limit: float,
        tolerance_rad: float,
        speed_m_s: float,
        n_robots: int,
    ) -> None:
        self.kp, self.ki, self.kd = kp, ki, kd
        self.integral_limit = integral_limit
        self.tolerance_rad = tolerance_rad
        self.speed_m_s = speed_m_s
        self.integral = np.zeros(n_robots)
        self.previous_error = np.zeros(n_robots)
        self.turning = np.ones(n_robots, bool)
        """True while the robot turns in place towards its target."""
        self.fresh = np.ones(n_robots, bool)
        """True on a robot's first tick towards a new target (no derivative yet)."""

    @classmethod
    def from_config(cls, config: ArenaConfig, n_robots: int) -> HeadingPID:
        pid = config.control.settings(PIDSettings, cls.name)
        return cls(
            kp=pid.heading_kp,
            ki=pid.heading_ki,
            kd=pid.heading_kd,
            integral_limit=pid.integral_limit,
            tolerance_rad=math.radians(pid.heading_tolerance_deg),
            speed_m_s=pid.linear_speed_m_s,
            n_robots=n_robots,
        )

    def reset(self, which: np.ndarray) -> None:
        self.integral[which] = 0.0
        self.previous_error[which] = 0.0
        self.turning[which] = True
        self.fresh[which] = True

    def control_point(self, poses: np.ndarray) -> np.ndarray:
        """The axle centre follows the route."""
        return poses[:, :2]

    def prepare_route(self, route_m: np.ndarray) -> np.ndarray:
        """The planned waypoints as they are: the robot re-aims at each."""
        return route_m

    def step(
        self, poses: np.ndarray, targets: np.ndarray, dt_s: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        bearing = np.arctan2(targets[:, 1] - poses[:, 1], targets[:, 0] - poses[:, 0])
        error = np.asarray(wrap_angle(bearing - poses[:, 2]))
        dt = np.maximum(dt_s, 1e-6)
        if self.ki > 0:
            self.integral += error * dt
            limit = self.integral_limit / self.ki
            np.clip(self.integral, -limit, limit, out=self.integral)
        derivative = np.where(self.fresh, 0.0, wrap_angle(error - self.previous_error) / dt)
        w = self.kp * error + self.ki * self.integral + self.kd * derivative
        self.previous_error[:] = error
        self.fresh[:] = False
        magnitude = np.abs(error)
        # turn in place until inside the tolerance; drive again and keep correcting;
        # fall back to turning only if the error grows well past it
        self.turning[:] = np.where(
            self.turning, magnitude > self.tolerance_rad, magnitude > 3 * self.tolerance_rad
        )
        v = np.where(self.turning, 0.0, self.speed_m_s)
        return v, w, error
