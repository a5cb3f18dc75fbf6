"""The range scan of a table, compiled: each robot's rays to the table's edges, the obstacles'
circles and convex pieces, and the other robots' discs, in closed form.

MultiNavigate casts the same rays on a distance field of 4 mm cells
(:func:`stack.perception.rays.cast_fleet_rays`), which reads the edges and the obstacles to
within about a cell; here they meet the obstacles' outlines themselves (no field to walk,
nor to keep per table), and the robots as that function meets them (discs of a robot
radius ahead of the ray's origin).
"""

from __future__ import annotations

import math

import numpy as np

from stack.compiled import entry, inner


@inner
def _edges(x, y, dx, dy, width, height):
    """How far along (dx, dy) from (x, y) the table's edge is (0 off the table)."""
    if x <= 0.0 or y <= 0.0 or x >= width or y >= height:
        return 0.0
    t = math.inf
    if dx > 0.0:
        t = min(t, (width - x) / dx)
    elif dx < 0.0:
        t = min(t, -x / dx)
    if dy > 0.0:
        t = min(t, (height - y) / dy)
    elif dy < 0.0:
        t = min(t, -y / dy)
    return t


@inner
def _circle(x, y, dx, dy, cx, cy, radius):
    """Distance along the ray to the circle (0 from inside it, inf where it misses)."""
    ox, oy = cx - x, cy - y
    along = ox * dx + oy * dy
    inside = ox * ox + oy * oy - radius * radius
    if inside <= 0.0:
        return 0.0
    if along <= 0.0:
        return math.inf
    perp2 = ox * ox + oy * oy - along * along
    if perp2 > radius * radius:
        return math.inf
    return along - math.sqrt(radius * radius - perp2)


@inner
def _convex(x, y, dx, dy, points, count):
    """Distance along the ray into the convex polygon ``points[:count]`` (counter-clockwise;
    0 from inside it, inf where it misses): Cyrus and Beck's clipping."""
    enter, leave = 0.0, math.inf
    for k in range(count):
        ax, ay = points[k, 0], points[k, 1]
        bx, by = points[(k + 1) % count, 0], points[(k + 1) % count, 1]
        nx, ny = by - ay, ax - bx  # outward
        room = nx * (ax - x) + ny * (ay - y)  # >= 0 where the origin is inside this edge
        rate = nx * dx + ny * dy
        if rate == 0.0:
            if room < 0.0:
                return math.inf
        elif rate < 0.0:
            enter = max(enter, room / rate)
        else:
            leave = min(leave, room / rate)
        if enter > leave:
            return math.inf
    return enter


@inner
def scan_table(
    r0,
    n,
    poses,
    angles,
    circles,
    n_circles,
    polys,
    n_verts,
    n_polys,
    bounds,
    width,
    height,
    max_range,
    radius,
    out,
):
    """Robots ``r0 : r0 + n``'s rays (headings ``angles`` from their own) into ``out``, each at
    most ``max_range``. ``bounds`` (P, 3): each piece's bounding circle, to skip the pieces
    out of range."""
    rays = angles.shape[0]
    ray_cos = np.empty(rays)
    ray_sin = np.empty(rays)
    for k in range(rays):
        ray_cos[k], ray_sin[k] = math.cos(angles[k]), math.sin(angles[k])
    dirs = np.empty((rays, 2))
    circle_near = np.empty(max(n_circles, 1), np.int64)
    circle_gap = np.empty(max(n_circles, 1))
    poly_near = np.empty(max(n_polys, 1), np.int64)
    poly_gap = np.empty(max(n_polys, 1))
    r2 = radius * radius
    for a in range(n):
        i = r0 + a
        x, y, heading = poses[i, 0], poses[i, 1], poses[i, 2]
        c, s = math.cos(heading), math.sin(heading)
        near_circles = 0  # the obstacles within range, and how far their bounds are
        for q in range(n_circles):
            gap = math.hypot(circles[q, 0] - x, circles[q, 1] - y) - circles[q, 2]
            if gap < max_range:
                circle_near[near_circles] = q
                circle_gap[near_circles] = gap
                near_circles += 1
        near_polys = 0
        for p in range(n_polys):
            gap = math.hypot(bounds[p, 0] - x, bounds[p, 1] - y) - bounds[p, 2]
            if gap < max_range:
                poly_near[near_polys] = p
                poly_gap[near_polys] = gap
                near_polys += 1
        for k in range(rays):
            dx = c * ray_cos[k] - s * ray_sin[k]
            dy = s * ray_cos[k] + c * ray_sin[k]
            dirs[k, 0], dirs[k, 1] = dx, dy
            best = min(_edges(x, y, dx, dy, width, height), max_range)
            for e in range(near_circles):
                if circle_gap[e] < best:
                    q = circle_near[e]
                    best = min(best, _circle(x, y, dx, dy, circles[q, 0], circles[q, 1], circles[q, 2]))
            for e in range(near_polys):
                if poly_gap[e] < best:
                    p = poly_near[e]
                    if (
                        poly_gap[e] > 0.0
                        and _circle(x, y, dx, dy, bounds[p, 0], bounds[p, 1], bounds[p, 2]) >= best
                    ):
                        continue  # the ray misses the piece's bounding circle, or meets it too far
                    best = min(best, _convex(x, y, dx, dy, polys[p], n_verts[p]))
            out[i, k] = best
        # the other robots, as discs ahead of the ray's origin
        reach = max_range + radius
        for b in range(n):
            if b == a:
                continue
            j = r0 + b
            ox, oy = poses[j, 0] - x, poses[j, 1] - y
            d2 = ox * ox + oy * oy
            if d2 >= reach * reach:
                continue
            for k in range(rays):
                along = dirs[k, 0] * ox + dirs[k, 1] * oy
                if along <= 0.0:
                    continue
                perp2 = d2 - along * along
                if perp2 > r2:
                    continue
                hit = max(along - math.sqrt(max(r2 - perp2, 0.0)), 0.0)
                if hit < out[i, k]:
                    out[i, k] = hit


@entry(
    "void(f8[:, ::1], f8[::1], f8[:, :, ::1], i8[::1], f8[:, :, :, ::1], i8[:, ::1], i8[::1], f8[:, :, ::1], "
    "f8, f8, f8, f8, f8[:, ::1])"
)
def scan_tables(
    poses, angles, circles, n_circles, polys, n_verts, n_polys, bounds, width, height, max_range, radius, out
):
    """Every table's scan (table t's robots ``t N : (t + 1) N``, N = R / T)."""
    tables = circles.shape[0]
    n = poses.shape[0] // tables
    for t in range(tables):
        scan_table(
            t * n,
            n,
            poses,
            angles,
            circles[t],
            n_circles[t],
            polys[t],
            n_verts[t],
            n_polys[t],
            bounds[t],
            width,
            height,
            max_range,
            radius,
            out,
        )
