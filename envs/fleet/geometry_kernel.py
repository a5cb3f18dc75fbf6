"""The fleet's contact geometry, compiled: signed distances and normals between the twin's
robot bodies (rounded squares), the table's walls and the obstacles' convex pieces.

The twin builds each robot as pymunk's ``Poly.create_box(size - 2 c, radius=c)`` with
``c`` a tenth of the body: a square of half side ``half_m`` (its core) with corners
rounded by ``round_m``. Two shapes touch where the distance between their cores is below
the sum of their roundings, as pymunk's collision finds them. A distance is negative
where the shapes overlap (by the penetration depth along the normal); the normal points
from the robot (the first shape) to the other.
"""

from __future__ import annotations

import math

import numpy as np

from stack.compiled import inner


@inner
def square_corners(x, y, heading, half, out):
    """The core square's four corners, counter-clockwise, into ``out`` (4, 2)."""
    c, s = math.cos(heading), math.sin(heading)
    k = 0
    for sx, sy in ((1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)):
        lx, ly = sx * half, sy * half
        out[k, 0] = x + c * lx - s * ly
        out[k, 1] = y + s * lx + c * ly
        k += 1


@inner
def _point_segment(px, py, ax, ay, bx, by):
    """Squared distance from (px, py) to segment ab, and the nearest point's (x, y)."""
    dx, dy = bx - ax, by - ay
    length2 = dx * dx + dy * dy
    t = 0.0
    if length2 > 0.0:
        t = min(max(((px - ax) * dx + (py - ay) * dy) / length2, 0.0), 1.0)
    qx, qy = ax + t * dx, ay + t * dy
    return (px - qx) ** 2 + (py - qy) ** 2, qx, qy


@inner
def polygon_distance(a, na, b, nb):
    """Signed distance between convex polygons ``a[:na]`` and ``b[:nb]`` (counter-clockwise
    vertices) and the unit normal from a to b. Apart: the nearest vertex-edge pair; overlapping:
    minus the smallest overlap over the edges' normals (separating axis theorem)."""
    # separating axes: each edge's outward normal, of both polygons
    depth = math.inf
    nx, ny = 1.0, 0.0
    separated = False
    for which in range(2):
        p, npts, q, nq = (a, na, b, nb) if which == 0 else (b, nb, a, na)
        for k in range(npts):
            after = k + 1 if k + 1 < npts else 0
            ex = p[after, 0] - p[k, 0]
            ey = p[after, 1] - p[k, 1]
            norm = math.sqrt(ex * ex + ey * ey)
            if norm == 0.0:
                continue
            ax, ay = ey / norm, -ex / norm  # outward for counter-clockwise vertices
            edge = p[k, 0] * ax + p[k, 1] * ay
            low = math.inf
            for j in range(nq):
                low = min(low, q[j, 0] * ax + q[j, 1] * ay)
            gap = low - edge  # how far q lies beyond p's edge
            if gap > 0.0:
                separated = True
                break
            if -gap < depth:
                depth = -gap
                nx, ny = (ax, ay) if which == 0 else (-ax, -ay)
        if separated:
            break
    if not separated:
        return -depth, nx, ny
    best = math.inf
    for which in range(2):
        p, npts, q, nq = (a, na, b, nb) if which == 0 else (b, nb, a, na)
        for j in range(npts):
            for k in range(nq):
                after = k + 1 if k + 1 < nq else 0
                d2, qx, qy = _point_segment(p[j, 0], p[j, 1], q[k, 0], q[k, 1], q[after, 0], q[after, 1])
                if d2 < best:
                    best = d2
                    dx, dy = qx - p[j, 0], qy - p[j, 1]
                    if which == 1:
                        dx, dy = -dx, -dy
                    norm = math.sqrt(d2)
                    if norm > 0.0:
                        nx, ny = dx / norm, dy / norm
    return math.sqrt(best), nx, ny


@inner
def square_circle_distance(x, y, heading, half, cx, cy, radius):
    """Signed distance from the core square of a robot at (x, y, heading) to a circle (of its
    core, less ``radius``), and the unit normal from the robot to the circle."""
    c, s = math.cos(heading), math.sin(heading)
    rx, ry = cx - x, cy - y
    lx, ly = c * rx + s * ry, -s * rx + c * ry  # the circle's centre in the robot's frame
    qx, qy = min(max(lx, -half), half), min(max(ly, -half), half)
    dx, dy = lx - qx, ly - qy
    d = math.sqrt(dx * dx + dy * dy)
    if d > 0.0:
        nlx, nly = dx / d, dy / d
        distance = d - radius
    else:  # the centre inside the square: out through the nearer side
        if half - abs(lx) < half - abs(ly):
            nlx, nly = (1.0 if lx >= 0 else -1.0), 0.0
            distance = -(half - abs(lx)) - radius
        else:
            nlx, nly = 0.0, (1.0 if ly >= 0 else -1.0)
            distance = -(half - abs(ly)) - radius
    return distance, c * nlx - s * nly, s * nlx + c * nly


@inner
def wall_distances(corners, width, height, out):
    """Each wall's distance to the core square (left, right, bottom, top), into ``out`` (4,);
    the walls' faces are the table's edges."""
    low_x, high_x, low_y, high_y = corners[0, 0], corners[0, 0], corners[0, 1], corners[0, 1]
    for k in range(1, corners.shape[0]):  # no array views: this runs for every robot near a wall
        low_x, high_x = min(low_x, corners[k, 0]), max(high_x, corners[k, 0])
        low_y, high_y = min(low_y, corners[k, 1]), max(high_y, corners[k, 1])
    out[0] = low_x
    out[1] = width - high_x
    out[2] = low_y
    out[3] = height - high_y


WALL_NORMALS = np.array([[-1.0, 0.0], [1.0, 0.0], [0.0, -1.0], [0.0, 1.0]])
"""From a robot towards each wall (left, right, bottom, top)."""
