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
def _clip(normals, count, dx, dy):
    """Distance along the ray (dx, dy) into a convex polygon from outside it, given each of its
    ``count`` edges' outward normal and how far inside that edge the ray's origin is
    (``normals`` (count, 3)); inf where it misses: Cyrus and Beck's clipping."""
    enter, leave = 0.0, math.inf
    for k in range(count):
        room = normals[k, 2]
        rate = normals[k, 0] * dx + normals[k, 1] * dy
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
def _any_meets(dx, dy, ox, oy, radius2):
    """Whether any of the rays (dx, dy) meets the disc of squared radius ``radius2`` ahead of
    them, at (ox, oy) from their origin (outside it): worked out for all of them at once,
    without a branch (most rays meet nothing, and only those that do need measuring)."""
    o2 = ox * ox + oy * oy
    meeting = 0
    for k in range(dx.shape[0]):
        along = ox * dx[k] + oy * dy[k]
        meeting += (along > 0.0) & (o2 - along * along <= radius2)
    return meeting > 0


@inner
def headings_of(poses, r0, r1, out):
    """Robots ``r0 : r1``'s headings' cosines and sines into ``out`` (R, 2): worked out once for
    the scan and the observation."""
    for r in range(r0, r1):
        out[r, 0], out[r, 1] = math.cos(poses[r, 2]), math.sin(poses[r, 2])


@inner
def ray_directions(angles):
    """Each ray's cosine and sine from the robot's heading, (rays, 2): worked out once a step."""
    out = np.empty((angles.shape[0], 2))
    for k in range(angles.shape[0]):
        out[k, 0], out[k, 1] = math.cos(angles[k]), math.sin(angles[k])
    return out


@inner
def scan_fleet(
    poses,
    headings,
    directions,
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
    """Every table's rays into ``out`` (table t's robots ``t N : (t + 1) N``, N = R / T), each at
    most ``max_range``. ``headings`` (R, 2): each robot's heading's cosine and sine
    (:func:`headings_of`); ``directions`` (rays, 2): each ray's cosine and sine from the
    robot's heading (:func:`ray_directions`); per table, its circles (T, C, 3), its pieces
    (T, P, V, 2) of ``n_verts`` (T, P) corners and their bounding circles ``bounds`` (T, P, 3),
    to skip the pieces out of range.

    Each robot's rays are met with one thing after another (the edges, each circle, each
    piece, each robot), what does not change from ray to ray worked out once for them all:
    a circle's offset, a piece's edges' normals and how far inside each edge the robot is.
    Every ray meets them in the same order as it would alone, so its reading is the same."""
    tables = circles.shape[0]
    n = poses.shape[0] // tables
    rays = directions.shape[0]
    dx = np.empty(rays)
    dy = np.empty(rays)
    best = np.empty(rays)
    enter = np.empty(rays)
    crossing = np.empty(rays, np.int64)
    others = np.empty((n + 3, 3))  # the other robots within reach: offset, squared distance
    normals = np.empty((polys.shape[2], 3))  # a piece's edges' outward normals and rooms
    r2 = radius * radius
    reach = max_range + radius
    for t in range(tables):
        r0 = t * n
        # the table's obstacles, taken once (each view of an array is counted in and out)
        table_circles, table_polys, table_verts, table_bounds = circles[t], polys[t], n_verts[t], bounds[t]
        for a in range(n):
            i = r0 + a
            x, y = poses[i, 0], poses[i, 1]
            c, s = headings[i, 0], headings[i, 1]
            off = x <= 0.0 or y <= 0.0 or x >= width or y >= height
            for k in range(rays):  # the table's edges: no branch but selections
                ux = c * directions[k, 0] - s * directions[k, 1]
                uy = s * directions[k, 0] + c * directions[k, 1]
                dx[k], dy[k] = ux, uy
                tx = (width - x if ux > 0.0 else -x) / ux if ux != 0.0 else math.inf
                ty = (height - y if uy > 0.0 else -y) / uy if uy != 0.0 else math.inf
                best[k] = 0.0 if off else min(min(tx, ty), max_range)
            for q in range(n_circles[t]):
                cr = table_circles[q, 2]
                ox, oy = table_circles[q, 0] - x, table_circles[q, 1] - y
                o2 = ox * ox + oy * oy
                gap = math.sqrt(o2) - cr  # no ray meets it nearer
                if gap >= max_range:
                    continue
                inside = o2 - cr * cr <= 0.0
                if not inside and not _any_meets(dx, dy, ox, oy, cr * cr):
                    continue
                for k in range(rays):  # without a branch (the compiler takes four rays at a time)
                    along = ox * dx[k] + oy * dy[k]
                    perp2 = o2 - along * along
                    meets = inside or (along > 0.0 and perp2 <= cr * cr)
                    hit = 0.0 if inside else along - math.sqrt(max(cr * cr - perp2, 0.0))
                    best[k] = min(best[k], hit) if meets and gap < best[k] else best[k]
            for p in range(n_polys[t]):
                bx, by, br = table_bounds[p, 0], table_bounds[p, 1], table_bounds[p, 2]
                ox, oy = bx - x, by - y
                o2 = ox * ox + oy * oy
                gap = math.sqrt(o2) - br
                if gap >= max_range:
                    continue
                if gap > 0.0 and o2 - br * br > 0.0 and not _any_meets(dx, dy, ox, oy, br * br):
                    continue  # every ray misses the piece's bounding circle
                bound_inside = o2 - br * br <= 0.0
                for k in range(rays):  # where each ray meets the bounding circle: no branch
                    along = ox * dx[k] + oy * dy[k]
                    perp2 = o2 - along * along
                    meets = along > 0.0 and perp2 <= br * br
                    first = along - math.sqrt(max(br * br - perp2, 0.0))
                    enter[k] = 0.0 if bound_inside else (first if meets else math.inf)
                # the rays that meet the bounding circle nearer than their reading, listed without a
                # branch; only those are clipped
                clipped = 0
                for k in range(rays):
                    crossing[clipped] = k
                    clipped += (gap < best[k]) & ((gap <= 0.0) | (enter[k] < best[k]))
                if clipped == 0:
                    continue
                # the piece's edges' normals, and how far inside each the robot is, once for its rays
                count = table_verts[p]
                inside = True
                for e in range(count):
                    ax, ay = table_polys[p, e, 0], table_polys[p, e, 1]
                    after = e + 1 if e + 1 < count else 0
                    ex, ey = table_polys[p, after, 0], table_polys[p, after, 1]
                    normals[e, 0], normals[e, 1] = ey - ay, ax - ex  # outward
                    normals[e, 2] = normals[e, 0] * (ax - x) + normals[e, 1] * (ay - y)  # >= 0: inside it
                    inside = inside and normals[e, 2] >= 0.0
                for e in range(clipped):
                    k = crossing[e]
                    best[k] = 0.0 if inside else min(best[k], _clip(normals, count, dx[k], dy[k]))
            # the other robots, as discs ahead of the ray's origin: those within reach listed
            # first (without a branch), padded to fours with discs no ray meets, then met four at
            # a time (each ray's reading kept in a register over four discs, not stored after each)
            within = 0
            for b in range(n):
                j = r0 + b
                ox, oy = poses[j, 0] - x, poses[j, 1] - y
                d2 = ox * ox + oy * oy
                others[within, 0], others[within, 1], others[within, 2] = ox, oy, d2
                within += (d2 < reach * reach) & (b != a)
            while within % 4:
                others[within, 0], others[within, 1], others[within, 2] = 0.0, 0.0, 2.0 * reach * reach
                within += 1
            for e in range(0, within, 4):
                for k in range(rays):
                    nearest = best[k]
                    for f in range(e, e + 4):
                        along = others[f, 0] * dx[k] + others[f, 1] * dy[k]
                        perp2 = others[f, 2] - along * along
                        hit = max(along - math.sqrt(max(r2 - perp2, 0.0)), 0.0)
                        nearest = min(nearest, hit if along > 0.0 and perp2 <= r2 else math.inf)
                    best[k] = nearest
            for k in range(rays):
                out[i, k] = best[k]


@entry(
    "void(f8[:, ::1], f8[::1], f8[:, :, ::1], i8[::1], f8[:, :, :, ::1], i8[:, ::1], i8[::1], f8[:, :, ::1], "
    "f8, f8, f8, f8, f8[:, ::1])"
)
def scan_tables(
    poses, angles, circles, n_circles, polys, n_verts, n_polys, bounds, width, height, max_range, radius, out
):
    """Every table's scan (table t's robots ``t N : (t + 1) N``, N = R / T): :func:`scan_fleet`."""
    headings = np.empty((poses.shape[0], 2))
    headings_of(poses, 0, poses.shape[0], headings)
    scan_fleet(
        poses,
        headings,
        ray_directions(angles),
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
    )
