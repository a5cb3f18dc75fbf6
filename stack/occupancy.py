"""The planner's map: an occupancy grid over the table, its distance field and guard band.

Cell (row r, column c) covers x in [c res, (c + 1) res) and y in
[r res, (r + 1) res): row 0 is the table's lower edge (y up, unlike an
image). A cell is an obstacle when its centre lies inside an obstacle polygon
(or a robot disc, optionally). The table's border counts as an obstacle.

``clearance_m`` holds, for each cell centre, a lower bound of its distance to
the nearest obstacle: the Euclidean distance transform to the nearest
obstacle cell centre, less half a cell diagonal (an obstacle reaches at most
that far beyond its cells' centres). The guard band is every cell whose
clearance is below ``guard_m``: a true disc-shaped dilation of the obstacles,
not a square kernel. Free space is the rest.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import cv2
import numpy as np

from stack.compiled import entry
from stack.config.schema import ArenaConfig

_SHIFT = 8
"""Sub-cell bits for polygon rasterisation."""


@dataclass(frozen=True, eq=False)
class OccupancyMap:
    resolution_m: float
    width_m: float
    height_m: float
    guard_m: float
    """Clearance a robot's centre needs: the robot radius plus the margin [m]."""
    occupied: np.ndarray
    """(rows, cols) bool: the cell centre is inside an obstacle."""
    clearance_m: np.ndarray
    """(rows, cols) float32: lower bound of the distance to the nearest obstacle or border [m]."""

    @property
    def shape(self) -> tuple[int, int]:
        rows, cols = self.occupied.shape
        return rows, cols

    @property
    def free(self) -> np.ndarray:
        """(rows, cols) bool: a robot centred on this cell keeps its guard band clear."""
        return self.clearance_m >= self.guard_m

    def cell_of(self, points_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Row and column indices of the cells holding (N, 2) points, clipped to the grid."""
        p = np.asarray(points_m, dtype=float).reshape(-1, 2)
        rows, cols = self.shape
        c = np.clip(np.floor(p[:, 0] / self.resolution_m).astype(int), 0, cols - 1)
        r = np.clip(np.floor(p[:, 1] / self.resolution_m).astype(int), 0, rows - 1)
        return r, c

    def clearance_at(self, points_m: np.ndarray) -> np.ndarray:
        """Clearance [m] at (N, 2) points, bilinear between cell centres; 0 off the table."""
        p = np.asarray(points_m, dtype=float).reshape(-1, 2)
        res = self.resolution_m
        rows, cols = self.shape
        fx = p[:, 0] / res - 0.5
        fy = p[:, 1] / res - 0.5
        x0 = np.clip(np.floor(fx).astype(int), 0, cols - 2)
        y0 = np.clip(np.floor(fy).astype(int), 0, rows - 2)
        tx = np.clip(fx - x0, 0.0, 1.0)
        ty = np.clip(fy - y0, 0.0, 1.0)
        g = self.clearance_m
        value = (
            g[y0, x0] * (1 - tx) * (1 - ty)
            + g[y0, x0 + 1] * tx * (1 - ty)
            + g[y0 + 1, x0] * (1 - tx) * ty
            + g[y0 + 1, x0 + 1] * tx * ty
        )
        # Bilinear interpolation of a 1-Lipschitz field can overshoot by at most
        # half a cell diagonal; take that off so the value stays a lower bound.
        value = value - res * math.sqrt(0.5)
        off = (p[:, 0] < 0) | (p[:, 1] < 0) | (p[:, 0] > self.width_m) | (p[:, 1] > self.height_m)
        return np.where(off, 0.0, np.maximum(value, 0.0))

    def with_guard(self, guard_m: float) -> OccupancyMap:
        """This map with another guard band (the clearance is the same: nothing is computed)."""
        return self if guard_m == self.guard_m else replace(self, guard_m=guard_m)

    def with_discs(self, discs_m: Sequence[tuple[float, float, float]]) -> OccupancyMap:
        """This map with discs (x, y, r) [m] added as obstacles: other robots, for a replan.

        The discs' distance is exact (|p - c| - r), so the field stays a lower
        bound of the distance to every obstacle; no distance transform runs
        again, which makes this several times cheaper than building the map anew.
        """
        if not discs_m:
            return self
        discs = np.asarray(discs_m, dtype=float).reshape(-1, 3)
        occupied, clearance = _add_discs(self.occupied, self.clearance_m, discs, self.resolution_m)
        return replace(self, occupied=occupied, clearance_m=clearance)

    def is_free(self, points_m: np.ndarray) -> np.ndarray:
        """Whether each of (N, 2) points keeps its guard band clear (cell lookup)."""
        r, c = self.cell_of(points_m)
        p = np.asarray(points_m, dtype=float).reshape(-1, 2)
        on_table = (p[:, 0] >= 0) & (p[:, 1] >= 0) & (p[:, 0] <= self.width_m) & (p[:, 1] <= self.height_m)
        return on_table & self.free[r, c]


@entry("Tuple((b1[:, ::1], f4[:, ::1]))(b1[:, ::1], f4[:, ::1], f8[:, ::1], f8)")
def _add_discs(occupied, clearance, discs, res):
    rows, cols = occupied.shape
    out_occupied = occupied.copy()
    out_clearance = clearance.copy()
    # A disc can only lower the field where it is nearer than what the field
    # holds already, so no further from its centre than r + the largest value.
    reach = np.float64(clearance.max())
    for k in range(discs.shape[0]):
        cx, cy, radius = discs[k, 0], discs[k, 1], discs[k, 2]
        r0 = max(int((cy - radius - reach) / res), 0)
        r1 = min(int((cy + radius + reach) / res) + 1, rows)
        c0 = max(int((cx - radius - reach) / res), 0)
        c1 = min(int((cx + radius + reach) / res) + 1, cols)
        for r in range(r0, r1):
            dy = (r + 0.5) * res - cy
            for c in range(c0, c1):
                dx = (c + 0.5) * res - cx
                limit = out_clearance[r, c] + radius
                d2 = dx * dx + dy * dy
                if d2 < limit * limit:
                    d = math.sqrt(d2) - radius
                    if d <= 0.0:
                        out_occupied[r, c] = True
                        out_clearance[r, c] = 0.0
                    else:
                        out_clearance[r, c] = d
    return out_occupied, out_clearance


def robot_radius_m(config: ArenaConfig) -> float:
    """Half the body diagonal: the circle a square robot sweeps when it turns in place."""
    return config.robot.body_size_m * math.sqrt(0.5)


def guard_band_m(config: ArenaConfig, margin_m: float | None = None) -> float:
    margin = config.perception.guard_margin_m if margin_m is None else margin_m
    return robot_radius_m(config) + margin


def build_map(
    polygons_m: Sequence[np.ndarray],
    *,
    width_m: float,
    height_m: float,
    resolution_m: float,
    guard_m: float,
    discs_m: Sequence[tuple[float, float, float]] = (),
    occupied: np.ndarray | None = None,
) -> OccupancyMap:
    """Rasterise obstacle polygons (and discs x, y, r) and compute the distance field.

    ``occupied`` may give a ready grid instead (a map image), to which the
    polygons and discs are added.
    """
    cols = int(round(width_m / resolution_m))
    rows = int(round(height_m / resolution_m))
    # One cell of border all round: the table's edge is an obstacle.
    grid = np.zeros((rows + 2, cols + 2), np.uint8)
    grid[0, :] = grid[-1, :] = grid[:, 0] = grid[:, -1] = 1
    if occupied is not None:
        if occupied.shape != (rows, cols):
            raise ValueError(
                f"occupied grid is {occupied.shape}, expected {(rows, cols)} for this table and resolution"
            )
        grid[1:-1, 1:-1] |= occupied.astype(np.uint8)
    scale = (1 << _SHIFT) / resolution_m
    # cell centre (c, r) sits at ((c + 0.5) res, (r + 0.5) res); padded index c + 1
    to_cells = [
        np.round((np.asarray(p, dtype=float) / resolution_m + 0.5) * (1 << _SHIFT)).astype(np.int32)
        for p in polygons_m
    ]
    if to_cells:
        cv2.fillPoly(grid, to_cells, 1, lineType=cv2.LINE_8, shift=_SHIFT)
    for x, y, r in discs_m:
        centre = (
            int(round((x / resolution_m + 0.5) * (1 << _SHIFT))),
            int(round((y / resolution_m + 0.5) * (1 << _SHIFT))),
        )
        cv2.circle(grid, centre, int(round(r * scale)), 1, thickness=-1, lineType=cv2.LINE_8, shift=_SHIFT)
    distance = cv2.distanceTransform((grid == 0).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    # OpenCV's float32 result can differ by an ulp with the threads that computed it; the
    # true distances between cell centres are square roots of whole numbers: snapped to
    # them, the map is the same whoever built it.
    # (In float32, in place: squares below 2**24 whose error is far below half a unit.)
    exact = np.sqrt(np.rint(np.multiply(distance, distance, out=distance), out=distance), out=distance)
    clearance = np.maximum(exact[1:-1, 1:-1] * resolution_m - resolution_m * math.sqrt(0.5), 0.0)
    return OccupancyMap(
        resolution_m=resolution_m,
        width_m=width_m,
        height_m=height_m,
        guard_m=guard_m,
        occupied=grid[1:-1, 1:-1].astype(bool),
        clearance_m=clearance.astype(np.float32),
    )


def map_from_config(
    config: ArenaConfig,
    polygons_m: Sequence[np.ndarray],
    *,
    margin_m: float | None = None,
    discs_m: Sequence[tuple[float, float, float]] = (),
) -> OccupancyMap:
    """The map for this table at the configured resolution and guard band."""
    return build_map(
        polygons_m,
        width_m=config.table.width_m,
        height_m=config.table.height_m,
        resolution_m=config.perception.grid_resolution_m,
        guard_m=guard_band_m(config, margin_m),
        discs_m=discs_m,
    )
