"""The state observation shared by Navigate and MultiNavigate (see envs.navigate)."""

from __future__ import annotations

import math

import numpy as np

from stack.geometry import wrap_angle


def state_observation(
    pose: np.ndarray,
    velocity: np.ndarray,
    goal: np.ndarray,
    ranges_m: np.ndarray,
    *,
    max_speed_m_s: float,
    max_turn_rad_s: float,
    diagonal_m: float,
    time_left_fraction: float,
    max_range_m: float,
) -> np.ndarray:
    """[goal distance / diagonal, sin and cos of the goal's bearing, v, w, time left (-1..1),
    ranges / max range], float32 in [-1, 1]."""
    x, y, heading = pose
    vx, vy, w = velocity
    v = vx * math.cos(heading) + vy * math.sin(heading)
    dx, dy = goal[0] - x, goal[1] - y
    bearing = wrap_angle(math.atan2(dy, dx) - heading)
    head = [
        min(math.hypot(dx, dy) / diagonal_m, 1.0),
        math.sin(bearing),
        math.cos(bearing),
        float(np.clip(v / max_speed_m_s, -1, 1)),
        float(np.clip(w / max_turn_rad_s, -1, 1)),
        max(time_left_fraction, 0.0) * 2 - 1,
    ]
    return np.concatenate(
        [np.asarray(head, np.float32), (np.asarray(ranges_m) / max_range_m).astype(np.float32)]
    )
