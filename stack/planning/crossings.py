"""Route crossings: pairs of planned routes that cross, or pass closer than two robot radii."""

from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations

import numpy as np


@dataclass(frozen=True)
class Crossing:
    robot_a: int
    robot_b: int
    kind: str
    """"cross" (the routes intersect) or "close" (they pass nearer than the limit)."""
    point_m: tuple[float, float]
    """Where: the intersection, or the midpoint of the closest approach."""
    distance_m: float
    """Closest approach of the two routes (0 when they cross)."""

    def as_json(self) -> dict:
        return {
            "robots": [self.robot_a, self.robot_b],
            "kind": self.kind,
            "point_m": [round(self.point_m[0], 4), round(self.point_m[1], 4)],
            "distance_m": round(self.distance_m, 4),
        }


def route_crossings(routes: dict[int, np.ndarray], min_distance_m: float) -> list[Crossing]:
    """For each pair of routes, whether and where they cross or come within ``min_distance_m``."""
    found = []
    for a, b in combinations(sorted(routes), 2):
        p = np.asarray(routes[a], dtype=float).reshape(-1, 2)
        q = np.asarray(routes[b], dtype=float).reshape(-1, 2)
        if len(p) < 2 or len(q) < 2:
            continue
        hit = _first_intersection(p, q)
        if hit is not None:
            found.append(Crossing(a, b, "cross", (float(hit[0]), float(hit[1])), 0.0))
            continue
        distance, where = _closest_approach(p, q)
        if distance < min_distance_m:
            found.append(Crossing(a, b, "close", (float(where[0]), float(where[1])), distance))
    return found


def _first_intersection(p: np.ndarray, q: np.ndarray) -> np.ndarray | None:
    a0, a1 = p[:-1, None, :], p[1:, None, :]
    b0, b1 = q[None, :-1, :], q[None, 1:, :]
    r = a1 - a0
    s = b1 - b0
    denom = r[..., 0] * s[..., 1] - r[..., 1] * s[..., 0]
    diff = b0 - a0
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (diff[..., 0] * s[..., 1] - diff[..., 1] * s[..., 0]) / denom
        u = (diff[..., 0] * r[..., 1] - diff[..., 1] * r[..., 0]) / denom
    hits = (denom != 0) & (t >= 0) & (t <= 1) & (u >= 0) & (u <= 1)
    if not hits.any():
        return None
    i, j = np.argwhere(hits)[0]
    return (a0[i, 0] + t[i, j] * r[i, 0]).ravel()


def _point_segment(points: np.ndarray, s0: np.ndarray, s1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distances from each of (N, 2) points to each of M segments, and the nearest points (N, M, 2)."""
    d = s1 - s0
    dd = np.maximum((d**2).sum(axis=1), 1e-18)
    t = np.clip(((points[:, None, :] - s0[None]) * d[None]).sum(axis=2) / dd[None], 0.0, 1.0)
    nearest = s0[None] + t[..., None] * d[None]
    return np.linalg.norm(points[:, None, :] - nearest, axis=2), nearest


def _closest_approach(p: np.ndarray, q: np.ndarray) -> tuple[float, np.ndarray]:
    """For non-crossing polylines the closest approach is at a vertex of one of them."""
    best, where = np.inf, p[0]
    for points, (s0, s1) in ((p, (q[:-1], q[1:])), (q, (p[:-1], p[1:]))):
        distance, nearest = _point_segment(points, s0, s1)
        k = np.unravel_index(np.argmin(distance), distance.shape)
        if distance[k] < best:
            best = float(distance[k])
            where = (points[k[0]] + nearest[k]) / 2
    return best, where
