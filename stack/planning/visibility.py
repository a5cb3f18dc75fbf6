"""The exact reference: the shortest route through the map's free space.

The shortest route among obstacles runs straight between corners of the
free space's boundary (Lozano-Perez and Wesley, 1979). The boundary here is
the guard band's edge as the grid has it: its outline is traced, simplified
to within a cell, and its convex corners (seen from free space) become
graph vertices, nudged about a cell diagonal into free space. Two vertices are joined
when the exact edge check passes; Dijkstra gives the route. It is valid on
the grid by construction, and within a few cells of the true optimum (the
nudge and the simplification), which is what tests and benchmarks compare
planners against.
"""

from __future__ import annotations

import cv2
import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from stack.metrics.run_metrics import path_length
from stack.occupancy import OccupancyMap
from stack.planning.collision import free_pairs, jump_grid, point_free

NUDGE_CELLS = 1.0


def corner_vertices(occupancy: OccupancyMap) -> np.ndarray:
    """Convex corners of the blocked region, two cells out into free space [m]."""
    res = occupancy.resolution_m
    blocked = np.pad((~occupancy.free).astype(np.uint8), 1, constant_values=1)
    contours, _ = cv2.findContours(blocked, cv2.RETR_LIST, cv2.CHAIN_APPROX_NONE)
    grid = jump_grid(occupancy)
    out = []
    for contour in contours:
        simple = cv2.approxPolyDP(contour, 1.0, True).reshape(-1, 2).astype(np.float64)
        if len(simple) < 3:
            continue
        # cell (col, row) of the padded grid -> metres of its centre
        points = (simple - 1 + 0.5) * res
        prev = np.roll(points, 1, axis=0)
        nxt = np.roll(points, -1, axis=0)
        for p, a, b in zip(points, prev, nxt, strict=True):
            u = a - p
            v = b - p
            nu, nv = np.linalg.norm(u), np.linalg.norm(v)
            if nu == 0 or nv == 0:
                continue
            bisector = u / nu + v / nv
            norm = np.linalg.norm(bisector)
            if norm < 1e-9:
                continue
            # step away from both neighbours, out of the blocked region
            for sign in (-1.0, 1.0):
                q = p + sign * bisector / norm * NUDGE_CELLS * res * 1.5
                if point_free(q[0], q[1], grid, res):
                    out.append(q)
                    break
    return np.array(out).reshape(-1, 2)


def shortest_route(
    occupancy: OccupancyMap, start_m: np.ndarray, goal_m: np.ndarray
) -> tuple[np.ndarray, float] | None:
    """The reference route from start to goal and its length, or None when there is none."""
    grid = jump_grid(occupancy)
    res = occupancy.resolution_m
    start = np.asarray(start_m, dtype=float)
    goal = np.asarray(goal_m, dtype=float)
    points = np.vstack([start, goal, corner_vertices(occupancy)])
    rows, cols = np.nonzero(free_pairs(np.ascontiguousarray(points, dtype=float), grid, res))
    weights = np.hypot(*(points[rows] - points[cols]).T)
    n = len(points)
    graph = csr_matrix((weights, (rows, cols)), shape=(n, n))
    distances, predecessors = dijkstra(graph, directed=False, indices=0, return_predecessors=True)
    if not np.isfinite(distances[1]):
        return None
    route = [1]
    while route[-1] != 0:
        route.append(int(predecessors[route[-1]]))
    path = points[route[::-1]]
    return path, path_length(path)
