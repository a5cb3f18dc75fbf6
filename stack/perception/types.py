"""What perception reports about one frame."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True, slots=True)
class RobotPose:
    """A robot seen on the table, in the world frame."""

    id: int
    x_m: float
    y_m: float
    heading_rad: float
    """Counter-clockwise from +x, wrapped to (-pi, pi]."""
    t_s: float
    heading_unwrapped_rad: float | None = None
    """The same heading made continuous across +-pi by the tracker (for plots)."""

    def as_array(self) -> np.ndarray:
        return np.array([self.x_m, self.y_m, self.heading_rad])


@dataclass(frozen=True, slots=True)
class Observation:
    t_s: float
    calibrated: bool
    """A table calibration was available for this frame (fresh, held or fixed)."""
    calibration_source: str
    """"markers" (this frame's reference markers), "held" (an earlier frame's),
    "fixed" (from config) or "none"."""
    robots: dict[int, RobotPose] = field(default_factory=dict)
    obstacles: list[np.ndarray] = field(default_factory=list)
    """Obstacle outlines, each (N, 2) in table metres, counter-clockwise."""
    markers_px: dict[int, np.ndarray] = field(default_factory=dict)
    """Every marker found, id -> (4, 2) refined corners in pixels (ArUco order)."""
    lost: frozenset[int] = frozenset()
    """Robots the tracker has not seen for longer than ``lost_after_s``."""
    elapsed_ms: float = 0.0
