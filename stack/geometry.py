"""Planar geometry shared by the whole project (SI units, world frame)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, overload

import numpy as np

if TYPE_CHECKING:  # the config's checks use this module: import its types only for annotations
    from stack.config.schema import Obstacle

CIRCLE_SEGMENTS = 96
"""Vertices of the polygon that stands for a circle (chord error 0.05 % of r)."""


@overload
def wrap_angle(angle: float) -> float: ...
@overload
def wrap_angle(angle: np.ndarray) -> np.ndarray: ...
def wrap_angle(angle: float | np.ndarray) -> float | np.ndarray:
    """Wrap angles to (-pi, pi]: a float for a float, an array for an array."""
    if isinstance(angle, float | int):
        return math.pi - (math.pi - angle) % (2 * math.pi)
    wrapped = np.pi - np.mod(np.pi - np.asarray(angle, dtype=float), 2 * np.pi)
    return float(wrapped) if np.ndim(wrapped) == 0 else wrapped


def obstacle_outline(obstacle: Obstacle, circle_segments: int = CIRCLE_SEGMENTS) -> np.ndarray:
    """The obstacle's outline as an (N, 2) array of vertices, counter-clockwise [m]."""
    from stack.config.schema import CircleObstacle, PolygonObstacle, RectObstacle

    if isinstance(obstacle, CircleObstacle):
        t = np.linspace(0.0, 2 * np.pi, circle_segments, endpoint=False)
        c = np.asarray(obstacle.center_m)
        return c + obstacle.radius_m * np.column_stack([np.cos(t), np.sin(t)])
    if isinstance(obstacle, RectObstacle):
        w, h = obstacle.size_m
        corners = np.array([[-w, -h], [w, -h], [w, h], [-w, h]]) / 2
        return np.asarray(obstacle.center_m) + corners @ rotation(math.radians(obstacle.angle_deg)).T
    if isinstance(obstacle, PolygonObstacle):
        points = np.asarray(obstacle.points_m, dtype=float)
        return points if polygon_area(points) > 0 else points[::-1].copy()
    raise TypeError(f"not an obstacle: {obstacle!r}")


def rotation(angle: float) -> np.ndarray:
    """2x2 rotation matrix for a counter-clockwise angle [rad]."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s], [s, c]])


def subdivide(route: np.ndarray, max_segment_m: float) -> np.ndarray:
    """The route with every segment cut into pieces of at most ``max_segment_m``."""
    route = np.asarray(route, dtype=float)
    starts, steps = route[:-1], np.diff(route, axis=0)
    pieces = np.maximum(np.ceil(np.linalg.norm(steps, axis=1) / max_segment_m), 1).astype(int)
    segment = np.repeat(np.arange(len(steps)), pieces)
    # k / pieces for k = 1 .. pieces within each segment
    k = np.arange(len(segment)) - np.repeat(np.cumsum(pieces) - pieces, pieces) + 1
    fraction = (k / pieces[segment])[:, None]
    return np.vstack([route[:1], starts[segment] + steps[segment] * fraction])


def densify(polygon: np.ndarray, max_segment_m: float) -> np.ndarray:
    """A closed (N, 2) polygon with every edge, the closing one too, cut into pieces of at
    most ``max_segment_m`` (the first point not repeated at the end)."""
    return subdivide(np.vstack([polygon, polygon[:1]]), max_segment_m)[:-1]


def polygon_area(points: np.ndarray) -> float:
    """Signed area (shoelace): positive when the vertices run counter-clockwise [m^2]."""
    x, y = points[:, 0], points[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def polygon_is_simple(points: np.ndarray) -> bool:
    """True when no two non-adjacent edges of the closed outline touch or cross."""
    n = len(points)
    a = points
    b = np.roll(points, -1, axis=0)
    for i in range(n):
        for j in range(i + 2, n):
            if i == 0 and j == n - 1:
                continue
            if _segments_intersect(a[i], b[i], a[j], b[j]):
                return False
    return True


def _segments_intersect(p1: np.ndarray, p2: np.ndarray, q1: np.ndarray, q2: np.ndarray) -> bool:
    def orient(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> float:
        return float((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))

    d1, d2 = orient(q1, q2, p1), orient(q1, q2, p2)
    d3, d4 = orient(p1, p2, q1), orient(p1, p2, q2)
    if d1 * d2 < 0 and d3 * d4 < 0:
        return True
    return any(
        abs(d) < 1e-15 and _on_segment(s, e, p)
        for d, s, e, p in ((d1, q1, q2, p1), (d2, q1, q2, p2), (d3, p1, p2, q1), (d4, p1, p2, q2))
    )


def _on_segment(s: np.ndarray, e: np.ndarray, p: np.ndarray) -> bool:
    return bool(min(s[0], e[0]) <= p[0] <= max(s[0], e[0]) and min(s[1], e[1]) <= p[1] <= max(s[1], e[1]))


def signed_distance_to_polygon(point: np.ndarray, outline: np.ndarray) -> float:
    """Distance from a point to a polygon's boundary, negative inside [m]."""
    p = np.asarray(point, dtype=float)
    a = outline
    b = np.roll(outline, -1, axis=0)
    ab = b - a
    t = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.einsum("ij,ij->i", ab, ab), 0.0, 1.0)
    nearest = a + t[:, None] * ab
    distance = float(np.min(np.linalg.norm(nearest - p, axis=1)))
    return -distance if point_in_polygon(p, outline) else distance


def point_in_polygon(point: np.ndarray, outline: np.ndarray) -> bool:
    """Even-odd rule: True when the point lies inside the closed outline."""
    x, y = float(point[0]), float(point[1])
    xa, ya = outline[:, 0], outline[:, 1]
    xb, yb = np.roll(xa, -1), np.roll(ya, -1)
    crosses = (ya > y) != (yb > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_cross = xa + (y - ya) * (xb - xa) / (yb - ya)
    return bool(np.count_nonzero(crosses & (x < x_cross)) % 2)
