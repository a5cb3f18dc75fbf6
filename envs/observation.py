"""The state observation shared by Navigate and MultiNavigate (see envs.navigate)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from stack.compiled import entry, inner

if TYPE_CHECKING:
    from stack.config.schema import ArenaConfig

OVERSAMPLE = 2
"""A camera observation is rendered at this many times its size, then averaged down."""


def observation_camera(config: ArenaConfig, size: tuple[int, int]) -> ArenaConfig:
    """The config with its camera scaled to frames ``OVERSAMPLE`` times ``size`` (w, h) wide,
    framing the table as the full camera does: a 96 x 64 observation averaged down from
    192 x 128 looks as one averaged down from 1280 x 720 does, at a fraction of the work."""
    camera = config.camera
    scale = OVERSAMPLE * size[0] / camera.width_px
    update: dict[str, object] = {
        "width_px": OVERSAMPLE * size[0],
        "height_px": max(round(camera.height_px * scale), 1),
        "px_per_m": camera.px_per_m * scale,
    }
    for name in ("fx", "fy"):
        if getattr(camera, name) is not None:
            update[name] = getattr(camera, name) * scale
    for name in ("cx", "cy"):  # pixel centres at integers: the origin moves with the scale
        if getattr(camera, name) is not None:
            update[name] = (getattr(camera, name) + 0.5) * scale - 0.5
    return config.model_copy(update={"camera": camera.model_copy(update=update)})


def state_observations(
    poses: np.ndarray,
    velocities: np.ndarray,
    goals: np.ndarray,
    ranges_m: np.ndarray,
    *,
    max_speed_m_s: float,
    max_turn_rad_s: float,
    diagonal_m: float,
    time_left_fraction: float | np.ndarray,
    max_range_m: float,
) -> np.ndarray:
    """Per robot of (N, 3) poses and velocities, (N, 2) goals and (N, R) ranges: [goal distance
    / diagonal, sin and cos of the goal's bearing, v, w, time left (-1..1), ranges / max
    range], (N, 6 + R) float32 in [-1, 1]. ``time_left_fraction``: one for all, or (N,)."""
    out = np.empty((len(poses), 6 + ranges_m.shape[1]), np.float32)
    time_left = (
        np.full(len(poses), time_left_fraction)
        if np.ndim(time_left_fraction) == 0
        else np.ascontiguousarray(time_left_fraction, dtype=np.float64)
    )
    return _observe(
        np.ascontiguousarray(poses, dtype=np.float64),
        np.ascontiguousarray(velocities, dtype=np.float64),
        np.ascontiguousarray(goals, dtype=np.float64),
        np.ascontiguousarray(ranges_m, dtype=np.float64),
        max_speed_m_s,
        max_turn_rad_s,
        diagonal_m,
        time_left,
        max_range_m,
        out,
    )


@entry("f4[:, ::1](f8[:, ::1], f8[:, ::1], f8[:, ::1], f8[:, ::1], f8, f8, f8, f8[::1], f8, f4[:, ::1])")
def _observe(poses, velocities, goals, ranges, max_speed, max_turn, diagonal, time_left, max_range, out):
    for i in range(poses.shape[0]):
        observe_row(
            i, math.cos(poses[i, 2]), math.sin(poses[i, 2]),
            poses, velocities, goals, ranges, max_speed, max_turn, diagonal, time_left, max_range, out,
        )  # fmt: skip
    return out


@inner
def observe_row(
    i, c, s, poses, velocities, goals, ranges, max_speed, max_turn, diagonal, time_left, max_range, out
):
    """Robot i's observation into ``out[i]``, its heading's cosine and sine given (``c``, ``s``:
    a caller that has them already, as the fleet's step, does not work them out again)."""
    v = velocities[i, 0] * c + velocities[i, 1] * s
    dx, dy = goals[i, 0] - poses[i, 0], goals[i, 1] - poses[i, 1]
    d = math.sqrt(dx * dx + dy * dy)  # hypot guards against overflow, slowly
    out[i, 0] = min(d / diagonal, 1.0)
    # the goal's bearing from the heading, by its sine and cosine: the goal's direction
    # turned back by the heading (no angle, so no arc tangent and no wrapping)
    out[i, 1] = (dy * c - dx * s) / d if d > 0.0 else -s
    out[i, 2] = (dx * c + dy * s) / d if d > 0.0 else c
    out[i, 3] = min(max(v / max_speed, -1.0), 1.0)
    out[i, 4] = min(max(velocities[i, 2] / max_turn, -1.0), 1.0)
    out[i, 5] = max(time_left[i], 0.0) * 2 - 1
    for k in range(ranges.shape[1]):
        out[i, 6 + k] = ranges[i, k] / max_range
