"""Edge checks against the occupancy map, exact at the map's resolution, compiled.

A point is valid when the grid cell holding it is free (its clearance is at
least the guard band, see :mod:`stack.occupancy`); a segment is
valid when every cell it passes through is free. ``segment_free`` decides
that without visiting every cell: where the clearance leaves slack s beyond
the guard band, every point within s - sqrt(2) res of the current point lies
in a free cell (the clearance is 1-Lipschitz over cell centres), so the walk
jumps ahead by that much; close to obstacles it steps from cell boundary to
cell boundary (Amanatides and Woo's traversal), so no thin wall or corner can
slip between two samples. ``segment_free_dense`` visits every cell, for tests
and for the final check of every route.

The walk reads a compact "jump grid" made once per map: per cell 0 when
blocked, 1 when free but close to the guard band (step cell by cell), and
k >= 2 when the walk may jump (k - 1) cells; a byte per cell keeps the grid
in cache.
"""

from __future__ import annotations

import math
import weakref

import numpy as np

from stack.compiled import entry, inner
from stack.occupancy import OccupancyMap

SQRT2 = math.sqrt(2.0)
_JUMP_GRIDS: weakref.WeakKeyDictionary[OccupancyMap, np.ndarray] = weakref.WeakKeyDictionary()


def jump_grid(occupancy: OccupancyMap) -> np.ndarray:
    """The map's jump grid (computed once per map, then cached)."""
    grid = _JUMP_GRIDS.get(occupancy)
    if grid is None:
        grid = _jump_cells(occupancy.clearance_m, occupancy.guard_m, occupancy.resolution_m)
        _JUMP_GRIDS[occupancy] = grid
    return grid


@entry("u1[:, ::1](f4[:, ::1], f8, f8)")
def _jump_cells(clearance: np.ndarray, guard: float, res: float) -> np.ndarray:
    rows, cols = clearance.shape
    out = np.empty((rows, cols), np.uint8)
    for r in range(rows):
        for c in range(cols):
            slack = np.float64(clearance[r, c]) - guard
            if slack < 0.0:
                out[r, c] = 0
            else:
                out[r, c] = min(max(math.floor((slack - SQRT2 * res) / res), 0.0), 254.0) + 1
    return out


@entry("b1(f8, f8, u1[:, ::1], f8)")
def point_free(x: float, y: float, grid: np.ndarray, res: float) -> bool:
    rows, cols = grid.shape
    if x < 0.0 or y < 0.0:
        return False
    c = int(x / res)
    r = int(y / res)
    return r < rows and c < cols and grid[r, c] != 0


@inner
def _walk(x0: float, y0: float, x1: float, y1: float, grid: np.ndarray, res: float, dense: bool) -> bool:
    if not point_free(x1, y1, grid, res):
        return False
    length = math.hypot(x1 - x0, y1 - y0)
    if length == 0.0:
        return True
    rows, cols = grid.shape
    inv = 1.0 / res
    dx = (x1 - x0) / length
    dy = (y1 - y0) / length
    step_c = 1 if dx > 0 else -1
    step_r = 1 if dy > 0 else -1
    delta_c = res / abs(dx) if dx != 0.0 else math.inf
    delta_r = res / abs(dy) if dy != 0.0 else math.inf
    t = 0.0
    while t < length:
        x = x0 + dx * t
        y = y0 + dy * t
        if x < 0.0 or y < 0.0:
            return False
        c = int(x * inv)
        r = int(y * inv)
        if r >= rows or c >= cols:
            return False
        v = grid[r, c]
        if v == 0:
            return False
        if v > 1 and not dense:
            t += (v - 1) * res
            continue
        # Close to the guard band: visit cell after cell (Amanatides and Woo)
        # until the clearance allows a jump again.
        next_c = t + (((c + 1) * res - x) / dx if dx > 0 else (c * res - x) / dx) if dx != 0.0 else math.inf
        next_r = t + (((r + 1) * res - y) / dy if dy > 0 else (r * res - y) / dy) if dy != 0.0 else math.inf
        while True:
            if next_c < next_r:
                t = next_c
                next_c += delta_c
                c += step_c
            else:
                t = next_r
                next_r += delta_r
                r += step_r
            if t >= length:
                return True
            if r < 0 or c < 0 or r >= rows or c >= cols:
                return False
            v = grid[r, c]
            if v == 0:
                return False
            if v > 1 and not dense:
                t += 1e-9 * res  # resume jumping from inside this cell
                break
    return True


@inner
def probe_blocked(
    x0: float, y0: float, x1: float, y1: float, length: float, grid: np.ndarray, res: float, spacing: float
) -> bool:
    """A cheap early "no": whether a point every ``spacing`` metres along the segment lies in a blocked cell.

    True proves the segment blocked; False proves nothing (the exact walk must
    still decide). Guarded obstacles are bands at least twice the guard band
    thick, so samples that far apart land inside every band a segment crosses
    whole: most blocked edges of a tree search are refused after a few byte
    reads instead of a walk. The endpoints are left to the walk.
    """
    rows, cols = grid.shape
    m = int(length / spacing) + 1
    inv = 1.0 / res
    for i in range(m):
        t = (i + 0.5) / m
        c = int((x0 + (x1 - x0) * t) * inv)
        r = int((y0 + (y1 - y0) * t) * inv)
        if 0 <= r < rows and 0 <= c < cols and grid[r, c] == 0:
            return True
    return False


@entry("b1(f8, f8, f8, f8, u1[:, ::1], f8)")
def segment_free(x0: float, y0: float, x1: float, y1: float, grid: np.ndarray, res: float) -> bool:
    """Whether every cell the segment passes through is free (see the module docstring)."""
    return _walk(x0, y0, x1, y1, grid, res, False)


@entry("b1(f8, f8, f8, f8, u1[:, ::1], f8)")
def segment_free_dense(x0: float, y0: float, x1: float, y1: float, grid: np.ndarray, res: float) -> bool:
    """The same verdict by visiting every cell along the segment (the reference check)."""
    return _walk(x0, y0, x1, y1, grid, res, True)


@entry("b1[:, ::1](f8[:, ::1], u1[:, ::1], f8)")
def free_pairs(points: np.ndarray, grid: np.ndarray, res: float) -> np.ndarray:
    """(K, K) upper triangle: whether the segment between points i < j is free (the
    visibility graph's edges)."""
    n = points.shape[0]
    free = np.zeros((n, n), dtype=np.bool_)
    for i in range(n):
        for j in range(i + 1, n):
            free[i, j] = _walk(points[i, 0], points[i, 1], points[j, 0], points[j, 1], grid, res, False)
    return free


@entry("b1[::1](f8[:, ::1], f8[:, ::1], u1[:, ::1], f8)")
def segments_free(starts: np.ndarray, ends: np.ndarray, grid: np.ndarray, res: float) -> np.ndarray:
    """(N,) whether each segment from ``starts[k]`` to ``ends[k]`` is free (a fleet's ways to
    its targets, in one call)."""
    n = starts.shape[0]
    free = np.empty(n, dtype=np.bool_)
    for k in range(n):
        free[k] = _walk(starts[k, 0], starts[k, 1], ends[k, 0], ends[k, 1], grid, res, False)
    return free


@entry("b1(f8[:, ::1], u1[:, ::1], f8, b1)")
def path_free(path: np.ndarray, grid: np.ndarray, res: float, dense: bool) -> bool:
    for k in range(path.shape[0] - 1):
        if not _walk(path[k, 0], path[k, 1], path[k + 1, 0], path[k + 1, 1], grid, res, dense):
            return False
    return True


def route_is_valid(occupancy: OccupancyMap, route_m: np.ndarray) -> bool:
    """The exact check of a whole route: every cell every segment passes through is free."""
    route = np.ascontiguousarray(route_m, dtype=np.float64).reshape(-1, 2)
    grid = jump_grid(occupancy)
    if len(route) == 1:
        return bool(point_free(route[0, 0], route[0, 1], grid, occupancy.resolution_m))
    return bool(path_free(route, grid, occupancy.resolution_m, True))
