"""Differential-drive kinematics of the reference system, over fleet arrays.

Wheel model: x' = R/2 (wr + wl) cos(phi), y' = R/2 (wr + wl) sin(phi),
phi' = R/L (wr - wl), with wheel angular speeds wr, wl [rad/s], wheel radius R
and wheel separation L. Unicycle inverse: wr = (2v + wL) / (2R),
wl = (2v - wL) / (2R). Wheel speeds cross the radio in RPM.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from stack.config.schema import RobotConfig

RPM_TO_RAD_S = 2.0 * np.pi / 60.0


@dataclass(frozen=True, kw_only=True)
class DiffDrive:
    """Geometry and wheel limit of one robot type."""

    wheel_radius_m: float
    wheel_base_m: float
    max_wheel_rpm: float

    def __post_init__(self) -> None:
        for name in ("wheel_radius_m", "wheel_base_m", "max_wheel_rpm"):
            if not getattr(self, name) > 0:
                raise ValueError(f"DiffDrive.{name} must be positive, got {getattr(self, name)}")

    @classmethod
    def from_config(cls, robot: RobotConfig) -> DiffDrive:
        return cls(
            wheel_radius_m=robot.wheel_radius_m,
            wheel_base_m=robot.wheel_base_m,
            max_wheel_rpm=robot.max_wheel_rpm,
        )

    @property
    def max_speed_m_s(self) -> float:
        """Forward speed with both wheels at the limit [m/s]."""
        return self.max_wheel_rpm * RPM_TO_RAD_S * self.wheel_radius_m

    @property
    def max_turn_rad_s(self) -> float:
        """Turn rate on the spot with the wheels at opposite limits [rad/s]."""
        return 2.0 * self.max_speed_m_s / self.wheel_base_m

    # Each of these takes arrays (a fleet) or plain floats (one robot: a float for a float,
    # at a fifth of the cost of arrays of one).
    def body_velocity(self, left_rpm: np.ndarray | float, right_rpm: np.ndarray | float) -> tuple:
        """Wheel speeds [RPM] -> (v [m/s], w [rad/s])."""
        if not isinstance(left_rpm, float):
            left_rpm, right_rpm = np.asarray(left_rpm), np.asarray(right_rpm)
        wl = left_rpm * RPM_TO_RAD_S
        wr = right_rpm * RPM_TO_RAD_S
        v = 0.5 * self.wheel_radius_m * (wr + wl)
        w = self.wheel_radius_m / self.wheel_base_m * (wr - wl)
        return v, w

    def wheel_rpm(self, v: np.ndarray | float, w: np.ndarray | float) -> tuple:
        """(v [m/s], w [rad/s]) -> (left, right) wheel speeds [RPM], unsaturated."""
        if not isinstance(v, float):
            v, w = np.asarray(v, dtype=float), np.asarray(w, dtype=float)
        scale = 1.0 / (2.0 * self.wheel_radius_m * RPM_TO_RAD_S)
        right = (2.0 * v + w * self.wheel_base_m) * scale
        left = (2.0 * v - w * self.wheel_base_m) * scale
        return left, right

    def saturate(self, left_rpm: np.ndarray | float, right_rpm: np.ndarray | float) -> tuple:
        """Scale both wheels of a robot by the same factor so neither exceeds the limit.

        Scaling both keeps the turning curvature w / v; clipping one wheel alone
        would bend the path.
        """
        if isinstance(left_rpm, float) and isinstance(right_rpm, float):
            peak_one = max(abs(left_rpm), abs(right_rpm))
            one = self.max_wheel_rpm / peak_one if peak_one > self.max_wheel_rpm else 1.0
            return left_rpm * one, right_rpm * one
        left = np.asarray(left_rpm, dtype=float)
        right = np.asarray(right_rpm, dtype=float)
        peak = np.maximum(np.abs(left), np.abs(right))
        factor = np.where(peak > self.max_wheel_rpm, self.max_wheel_rpm / np.maximum(peak, 1e-12), 1.0)
        return left * factor, right * factor


def within_wheels(
    v: np.ndarray, w: np.ndarray, wheel_speed_m_s: float, half_base_m: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(v [m/s], w [rad/s]) scaled down, where a wheel would have to turn faster than it can
    (``wheel_speed_m_s`` at its rim), to the fastest the wheels can, keeping each robot's
    curvature; and each command's load: its faster wheel over that limit (above 1: scaled)."""
    load = (np.abs(v) + np.abs(w) * half_base_m) / wheel_speed_m_s
    scale = np.minimum(1.0, 1.0 / np.maximum(load, 1e-12))
    return v * scale, w * scale, load
