"""Range readings over the map's distance field (a simulated range scan), compiled."""

from __future__ import annotations

import math

import numpy as np

from stack.compiled import entry, inner
from stack.occupancy import OccupancyMap


@inner
def _trace(x, y, dx, dy, clearance, res, max_range):
    """The distance along the ray from (x, y) in direction (dx, dy) to the first cell with
    no clearance, or to the map's edge, capped at ``max_range``."""
    rows, cols = clearance.shape
    floor = 0.5 * res
    slack = res * math.sqrt(0.5)  # a cell's value is its centre's; the point may sit half a diagonal off
    t = 0.0
    for _ in range(64):
        px, py = x + dx * t, y + dy * t
        c = int(px / res) if px >= 0.0 else -1
        r = int(py / res) if py >= 0.0 else -1
        if r < 0 or c < 0 or r >= rows or c >= cols:
            break
        step = clearance[r, c] - slack
        if step < floor or t >= max_range:
            break
        t += step
    return min(t, max_range)


@entry("f8[::1](f8, f8, f8, f8[::1], f4[:, ::1], f8, f8, f8[::1])")
def _cast(x, y, heading, angles, clearance, res, max_range, out):
    for k in range(angles.shape[0]):
        dx = math.cos(heading + angles[k])
        dy = math.sin(heading + angles[k])
        out[k] = _trace(x, y, dx, dy, clearance, res, max_range)
    return out


@entry("f8[:, ::1](f8[:, ::1], f8[::1], f4[:, :, ::1], f8, f8, f8[:, ::1])")
def _cast_each(poses, angles, clearances, res, max_range, out):
    for i in range(poses.shape[0]):
        _cast(poses[i, 0], poses[i, 1], poses[i, 2], angles, clearances[i], res, max_range, out[i])
    return out


@entry("f8[:, ::1](f8[:, ::1], f8[::1], f4[:, ::1], f8, f8, f8, f8[:, ::1])")
def _cast_fleet(poses, angles, clearance, res, max_range, radius, out):
    n = poses.shape[0]
    r2 = radius * radius
    # A robot whose centre is farther than the range and a radius meets a ray beyond the
    # range, where it changes no reading: each robot's rays meet only the ones within reach
    # (the bound a hair wide, so that rounding never drops one that counts).
    reach = max_range + radius
    reach2 = reach * reach * (1.0 + 1e-9)
    near = np.empty(n, np.int64)
    for i in range(n):
        x, y, heading = poses[i, 0], poses[i, 1], poses[i, 2]
        m = 0
        for j in range(n):
            ox, oy = poses[j, 0] - x, poses[j, 1] - y
            if j != i and ox * ox + oy * oy <= reach2:
                near[m] = j
                m += 1
        for k in range(angles.shape[0]):
            dx = math.cos(heading + angles[k])
            dy = math.sin(heading + angles[k])
            best = _trace(x, y, dx, dy, clearance, res, max_range)
            for q in range(m):
                j = near[q]
                ox, oy = poses[j, 0] - x, poses[j, 1] - y
                along = dx * ox + dy * oy
                perp2 = ox * ox + oy * oy - along * along
                if along <= 0.0 or perp2 > r2:
                    continue
                best = min(best, max(along - math.sqrt(max(r2 - perp2, 0.0)), 0.0))
            out[i, k] = best
    return out


def cast_fleet_rays(
    occupancy: OccupancyMap,
    poses: np.ndarray,
    angles_rad: np.ndarray,
    max_range_m: float,
    robot_radius_m: float,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """(N, R) range readings of every robot of (N, 3) poses, as :func:`cast_rays` reads them,
    each also stopped by the other robots' circles of ``robot_radius_m``."""
    result = np.empty((len(poses), len(angles_rad))) if out is None else out
    return _cast_fleet(
        np.ascontiguousarray(poses, dtype=np.float64),
        np.ascontiguousarray(angles_rad, dtype=np.float64),
        occupancy.clearance_m,
        occupancy.resolution_m,
        float(max_range_m),
        float(robot_radius_m),
        result,
    )


def cast_rays_on_maps(
    clearances_m: np.ndarray,
    resolution_m: float,
    poses: np.ndarray,
    angles_rad: np.ndarray,
    max_range_m: float,
    out: np.ndarray,
) -> np.ndarray:
    """(N, R) range readings as :func:`cast_rays` reads them, robot i of (N, 3) poses on map i
    of (N, H, W) clearances (maps of one size and resolution), into ``out``."""
    return _cast_each(
        np.ascontiguousarray(poses, dtype=np.float64),
        np.ascontiguousarray(angles_rad, dtype=np.float64),
        clearances_m,
        float(resolution_m),
        float(max_range_m),
        out,
    )


def cast_rays(
    occupancy: OccupancyMap,
    point_m: np.ndarray,
    heading_rad: float,
    angles_rad: np.ndarray,
    max_range_m: float,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """Distance [m] from the point along each ray (angles relative to the heading) to the
    nearest obstacle or table edge, within about a cell, capped at ``max_range_m``.

    Sphere tracing: each ray advances by the clearance where it stands (less
    half a cell diagonal), so it never steps over an obstacle.
    """
    result = np.empty(len(angles_rad)) if out is None else out
    return _cast(
        float(point_m[0]),
        float(point_m[1]),
        float(heading_rad),
        np.ascontiguousarray(angles_rad, dtype=np.float64),
        occupancy.clearance_m,
        occupancy.resolution_m,
        float(max_range_m),
        result,
    )
