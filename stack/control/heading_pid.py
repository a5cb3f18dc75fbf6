"""The reference system's heading PID, for the whole fleet.

Turn in place towards the target until the heading error is inside the
tolerance, then drive at a constant speed while the PID keeps correcting the
heading; a new waypoint whose bearing is outside the tolerance makes the
robot turn in place again. A discrete PID on the wrapped heading error with
the measured sample time, the integral clamped (anti-windup).
"""

from __future__ import annotations

import math

import numpy as np

from stack.config.schema import ArenaConfig
from stack.geometry import wrap_angle


class HeadingPID:
    name = "pid"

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
        control = config.control
        return cls(
            kp=control.heading_kp,
            ki=control.heading_ki,
            kd=control.heading_kd,
            integral_limit=control.integral_limit,
            tolerance_rad=math.radians(control.heading_tolerance_deg),
            speed_m_s=control.linear_speed_m_s,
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
