"""Route post-processing against the map: shortcuts, then optional corner rounding.

Shortcutting (Geraerts and Overmars, "Creating high-quality paths for motion
planning", IJRR 2007): a greedy pass first joins each waypoint to the
farthest later waypoint it sees; then random partial shortcuts join two
points anywhere along the route (not only waypoints) when the straight
segment between them is free; last, each waypoint is pulled towards the
chord of its neighbours as far as both edges stay free (a bisection), and
that twice more after putting a waypoint in the middle of every segment, so
that the route can also hug rounded guard bands (a disc's band is an arc,
which a few straight segments only approximate). The route tightens around
obstacle corners towards the locally shortest one.
Every cut is checked with the same exact edge test as the planner, so the
route never enters the guard band.

Smoothing cuts each corner Chaikin's way (points at 1/4 and 3/4 of each
segment), keeping a corner where the cut would touch the guard band.
"""

from __future__ import annotations

import math

import numpy as np

from stack.compiled import entry, inner
from stack.occupancy import OccupancyMap
from stack.planning.collision import jump_grid, segment_free


@entry("f8[:, ::1](f8[:, ::1], u1[:, ::1], f8)")
def _greedy(route, grid, res):
    n = route.shape[0]
    keep = np.zeros(n, np.int64)
    count = 0
    i = 0
    keep[count] = 0
    count += 1
    while i < n - 1:
        j = n - 1
        while j > i + 1 and not segment_free(route[i, 0], route[i, 1], route[j, 0], route[j, 1], grid, res):
            j -= 1
        keep[count] = j
        count += 1
        i = j
    out = np.empty((count, 2))
    for k in range(count):
        out[k] = route[keep[k]]
    return out


@inner
def _point_at(route, lengths, s):
    """The point at arc length s along the route, and the segment it lies on."""
    k = 0
    while k < lengths.shape[0] - 2 and lengths[k + 1] < s:
        k += 1
    seg = lengths[k + 1] - lengths[k]
    t = 0.0 if seg == 0.0 else (s - lengths[k]) / seg
    return (
        route[k, 0] + t * (route[k + 1, 0] - route[k, 0]),
        route[k, 1] + t * (route[k + 1, 1] - route[k, 1]),
        k,
    )


@entry("f8[:, ::1](f8[:, ::1], f8[:, ::1], u1[:, ::1], f8)")
def _partial_shortcuts(route, randoms, grid, res):
    for row in range(randoms.shape[0]):
        n = route.shape[0]
        if n < 3:
            return route
        lengths = np.zeros(n)
        for k in range(1, n):
            lengths[k] = lengths[k - 1] + math.hypot(
                route[k, 0] - route[k - 1, 0], route[k, 1] - route[k - 1, 1]
            )
        total = lengths[n - 1]
        s0 = randoms[row, 0] * total
        s1 = randoms[row, 1] * total
        if s0 > s1:
            s0, s1 = s1, s0
        ax, ay, ka = _point_at(route, lengths, s0)
        bx, by, kb = _point_at(route, lengths, s1)
        if kb <= ka:
            continue  # both on one segment: nothing to gain
        direct = math.hypot(bx - ax, by - ay)
        if direct >= (s1 - s0) - 1e-12:
            continue
        if not segment_free(ax, ay, bx, by, grid, res):
            continue
        # route[:ka+1], a, b, route[kb+1:]
        out = np.empty((ka + 1 + 2 + n - kb - 1, 2))
        out[: ka + 1] = route[: ka + 1]
        out[ka + 1, 0] = ax
        out[ka + 1, 1] = ay
        out[ka + 2, 0] = bx
        out[ka + 2, 1] = by
        out[ka + 3 :] = route[kb + 1 :]
        route = _drop_collinear(out, grid, res)
    return route


@entry("f8[:, ::1](f8[:, ::1], u1[:, ::1], f8, i8)")
def _tighten(route, grid, res, passes):
    """Pull each interior waypoint towards the chord of its neighbours as far as stays free."""
    for _ in range(passes):
        for k in range(1, route.shape[0] - 1):
            ax, ay = route[k - 1, 0], route[k - 1, 1]
            px, py = route[k, 0], route[k, 1]
            bx, by = route[k + 1, 0], route[k + 1, 1]
            ux, uy = bx - ax, by - ay
            uu = ux * ux + uy * uy
            if uu == 0.0:
                continue
            t = min(max(((px - ax) * ux + (py - ay) * uy) / uu, 0.0), 1.0)
            cx, cy = ax + t * ux, ay + t * uy
            lo, hi = 0.0, 1.0
            for _step in range(12):
                mid = 0.5 * (lo + hi)
                qx, qy = px + mid * (cx - px), py + mid * (cy - py)
                if segment_free(ax, ay, qx, qy, grid, res) and segment_free(qx, qy, bx, by, grid, res):
                    lo = mid
                else:
                    hi = mid
            route[k, 0] = px + lo * (cx - px)
            route[k, 1] = py + lo * (cy - py)
    return _drop_collinear(route, grid, res)


def _subdivide(route: np.ndarray) -> np.ndarray:
    """The route with a waypoint added in the middle of every segment."""
    mid = 0.5 * (route[:-1] + route[1:])
    out = np.empty((2 * len(route) - 1, 2))
    out[0::2] = route
    out[1::2] = mid
    return out


@inner
def _drop_collinear(route, grid, res):
    """Drop repeated waypoints and waypoints on the straight line through their neighbours,
    where the one segment that replaces their two is itself free.

    Each waypoint is judged against the last one kept (not its original
    neighbour), so that two coinciding corners do not both vanish. "On the
    line" is to within 1e-9 rad, and a route pulled taut runs along the guard
    band's cells: through a cell's corner the two segments can pass where the
    one does not, so the one is checked before it replaces them.
    """
    n = route.shape[0]
    keep = np.ones(n, np.bool_)
    last = 0
    for k in range(1, n - 1):
        ux, uy = route[k, 0] - route[last, 0], route[k, 1] - route[last, 1]
        vx, vy = route[k + 1, 0] - route[k, 0], route[k + 1, 1] - route[k, 1]
        lu, lv = math.hypot(ux, uy), math.hypot(vx, vy)
        straight = abs(ux * vy - uy * vx) < 1e-9 * lu * lv and ux * vx + uy * vy > 0
        if (lu < 1e-9 or lv < 1e-9 or straight) and segment_free(
            route[last, 0], route[last, 1], route[k + 1, 0], route[k + 1, 1], grid, res
        ):
            keep[k] = False
        else:
            last = k
    return route[keep]


@entry("f8[:, ::1](f8[:, ::1], u1[:, ::1], f8)")
def _chaikin(route, grid, res):
    n = route.shape[0]
    out = np.empty((2 * n, 2))
    m = 0
    out[m] = route[0]
    m += 1
    for k in range(1, n - 1):
        px, py = route[k - 1, 0], route[k - 1, 1]
        cx, cy = route[k, 0], route[k, 1]
        nx, ny = route[k + 1, 0], route[k + 1, 1]
        ax, ay = 0.75 * cx + 0.25 * px, 0.75 * cy + 0.25 * py
        bx, by = 0.75 * cx + 0.25 * nx, 0.75 * cy + 0.25 * ny
        prev_x, prev_y = out[m - 1, 0], out[m - 1, 1]
        if (
            segment_free(prev_x, prev_y, ax, ay, grid, res)
            and segment_free(ax, ay, bx, by, grid, res)
            and segment_free(bx, by, nx, ny, grid, res)
        ):
            out[m, 0], out[m, 1] = ax, ay
            out[m + 1, 0], out[m + 1, 1] = bx, by
            m += 2
        else:
            out[m, 0], out[m, 1] = cx, cy
            m += 1
    out[m] = route[n - 1]
    m += 1
    return out[:m].copy()


def shortcut(
    route_m: np.ndarray, occupancy: OccupancyMap, rng: np.random.Generator, attempts: int = 300
) -> np.ndarray:
    """The route shortened by a greedy pass and ``attempts`` random partial shortcuts."""
    route = np.ascontiguousarray(route_m, dtype=np.float64)
    if len(route) < 3:
        return route.copy()
    args = (jump_grid(occupancy), occupancy.resolution_m)
    route = _greedy(route, *args)
    route = _partial_shortcuts(route, rng.random((attempts, 2)), *args)
    route = _tighten(route.copy(), *args, 4)
    for _ in range(2):
        route = _tighten(_subdivide(route), *args, 4)
    return _greedy(route, *args)


def smooth(route_m: np.ndarray, occupancy: OccupancyMap, passes: int = 3) -> np.ndarray:
    """Chaikin corner cutting, ``passes`` times, keeping clear of the guard band."""
    route = np.ascontiguousarray(route_m, dtype=np.float64)
    for _ in range(passes):
        if len(route) < 3:
            break
        route = _chaikin(route, jump_grid(occupancy), occupancy.resolution_m)
    return route
