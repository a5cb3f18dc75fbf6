"""Obstacle outlines: every dark region on the table that is not a marker or a robot.

The table region (inset a little from its edge) is thresholded (Otsu's level
over the table, or a fixed level), reference markers and detected robot bodies
are masked out, and each remaining region's outer contour is traced. Contours
run through the centres of boundary pixels, half a pixel inside the true edge;
each contour point is therefore moved along its normal to where the grey
profile steps from dark to light (:func:`stack.perception.edges.crossing_offsets`),
which puts the outline on the edge to a tenth of a pixel. Concave shapes stay
concave.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import cv2
import numpy as np

from stack.config.schema import ArenaConfig
from stack.geometry import densify, polygon_area
from stack.markers import reference_marker_corners
from stack.perception.calibration import TableCalibration
from stack.perception.edges import crossing_offsets
from stack.perception.types import RobotPose

TABLE_INSET_M = 0.004
"""The table's own edge is not searched: the floor beyond it is dark too."""
NORMAL_SPAN = 2
"""Contour points on each side used for a point's normal."""
EDGE_STEP_M = 0.01
"""Spacing of the points the table's edge is drawn through in the search mask [m]."""


class ObstacleExtractor:
    def __init__(self, config: ArenaConfig) -> None:
        self.config = config
        self._reference = reference_marker_corners(config)
        self._static_mask: np.ndarray | None = None
        self._mask_homography: np.ndarray | None = None
        self.last_threshold = 0.0

    def extract(
        self, gray: np.ndarray, calibration: TableCalibration, robots: Iterable[RobotPose]
    ) -> list[np.ndarray]:
        """Obstacle outlines in table metres, each (N, 2) counter-clockwise."""
        if not calibration.calibrated:
            return []
        static = self._search_mask(gray.shape, calibration)
        search = static.copy()
        px_per_m = calibration.px_per_m()
        for polygon in self._robot_footprints(robots):
            cv2.fillPoly(search, [np.round(calibration.to_pixels(polygon)).astype(np.int32)], 0)

        threshold: float
        if self.config.perception.obstacle_threshold is None:
            threshold = otsu_threshold(gray[::4, ::4], static[::4, ::4])
        else:
            threshold = self.config.perception.obstacle_threshold
        self.last_threshold = float(threshold)
        # dark where gray < threshold, within the search mask
        _, dark = cv2.threshold(gray, threshold - 0.5, 255, cv2.THRESH_BINARY_INV)
        cv2.bitwise_and(dark, search, dst=dark)
        contours, _ = cv2.findContours(dark, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        min_area_px = self.config.perception.min_obstacle_area_m2 * px_per_m**2
        kept = [c.reshape(-1, 2).astype(np.float64) for c in contours if cv2.contourArea(c) >= min_area_px]
        kept = [c for c in kept if len(c) >= 4]
        if not kept:
            return []
        refined = _refine_outlines(gray, kept)
        outlines = []
        for contour in refined:
            simple = cv2.approxPolyDP(contour.astype(np.float32).reshape(-1, 1, 2), 0.35, True).reshape(-1, 2)
            if len(simple) < 3:
                continue
            table = calibration.to_table(simple)
            outlines.append(table if polygon_area(table) > 0 else table[::-1].copy())
        return outlines

    def _search_mask(self, shape: tuple[int, ...], calibration: TableCalibration) -> np.ndarray:
        """The table, inset, without the reference markers; cached per homography."""
        H = calibration.homography
        assert H is not None, "a calibrated table has a homography"
        if (
            self._static_mask is not None
            and self._mask_homography is not None
            and np.array_equal(H, self._mask_homography)
        ):
            return self._static_mask
        table = self.config.table
        inset = TABLE_INSET_M
        outline = np.array(
            [
                [inset, inset],
                [table.width_m - inset, inset],
                [table.width_m - inset, table.height_m - inset],
                [inset, table.height_m - inset],
            ]
        )
        mask = np.zeros(shape[:2], np.uint8)
        # Densified: through a distorting lens the table's straight edges are curves.
        edge = np.round(calibration.to_pixels(densify(outline, EDGE_STEP_M))).astype(np.int32)
        cv2.fillPoly(mask, [edge], 255)
        margin = self.config.perception.robot_mask_margin_m
        for corners in self._reference.values():
            centre = corners.mean(axis=0)
            grown = centre + (corners - centre) * (1 + 2 * margin / self.config.markers.reference_marker_m)
            cv2.fillPoly(mask, [np.round(calibration.to_pixels(grown)).astype(np.int32)], 0)
        self._static_mask = mask
        self._mask_homography = None if H is None else H.copy()
        return mask

    def _robot_footprints(self, robots: Iterable[RobotPose]) -> list[np.ndarray]:
        half = self.config.robot.body_size_m / 2 + self.config.perception.robot_mask_margin_m
        square = np.array([[half, half], [half, -half], [-half, -half], [-half, half]])
        out = []
        for pose in robots:
            c, s = math.cos(pose.heading_rad), math.sin(pose.heading_rad)
            out.append(square @ np.array([[c, s], [-s, c]]) + (pose.x_m, pose.y_m))
        return out


def otsu_threshold(gray: np.ndarray, mask: np.ndarray | None = None) -> float:
    """Otsu's threshold of the grey levels under ``mask`` (views are fine)."""
    values = gray[mask > 0] if mask is not None else gray.ravel()
    hist = np.bincount(values, minlength=256).astype(np.float64)
    total = hist.sum()
    if total == 0:
        return 128.0
    levels = np.arange(256)
    weight0 = np.cumsum(hist)
    weight1 = total - weight0
    mean0 = np.cumsum(hist * levels)
    with np.errstate(divide="ignore", invalid="ignore"):
        between = (mean0[-1] * weight0 / total - mean0) ** 2 / (weight0 * weight1)
    between[~np.isfinite(between)] = 0
    return float(np.argmax(between) + 1)


def _refine_outlines(gray: np.ndarray, contours: list[np.ndarray]) -> list[np.ndarray]:
    """Move every contour point along its outward normal onto the grey edge."""
    lengths = [len(c) for c in contours]
    points = np.concatenate(contours)
    normals = np.concatenate([_outward_normals(c) for c in contours])
    offsets, crossed, contrast = crossing_offsets(gray, points, normals)
    offsets = np.where(crossed & contrast, offsets, 0.5)  # no clean profile: the half-pixel shift alone
    moved = points + offsets[:, None] * normals
    return np.split(moved, np.cumsum(lengths)[:-1])


def _outward_normals(contour: np.ndarray) -> np.ndarray:
    forward = np.roll(contour, -NORMAL_SPAN, axis=0) - np.roll(contour, NORMAL_SPAN, axis=0)
    normal = np.column_stack([forward[:, 1], -forward[:, 0]])
    normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-9)
    # Outward: the side the area grows on. Image y points down, so flip by orientation.
    if polygon_area(contour) < 0:
        normal = -normal
    return normal
