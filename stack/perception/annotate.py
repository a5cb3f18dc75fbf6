"""The monitoring image: what perception saw, drawn over the frame."""

from __future__ import annotations

import math

import cv2
import numpy as np

from stack.occupancy import OccupancyMap
from stack.perception.calibration import TableCalibration
from stack.perception.types import Observation

MARKER = (0, 200, 0)
ROBOT = (255, 140, 0)
OBSTACLE = (0, 0, 255)
GUARD = (0, 165, 255)
TEXT = (20, 20, 20)


def annotate(
    image: np.ndarray,
    observation: Observation,
    calibration: TableCalibration,
    occupancy: OccupancyMap | None = None,
) -> np.ndarray:
    """A BGR copy of the frame with markers, ids, headings, obstacle outlines and,
    given the occupancy map, the edge of its guard band."""
    out = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR) if image.ndim == 2 else image.copy()
    for marker_id, corners in observation.markers_px.items():
        cv2.polylines(out, [np.round(corners).astype(np.int32)], True, MARKER, 1, cv2.LINE_AA)
        cv2.circle(out, tuple(np.round(corners[0]).astype(int)), 2, MARKER, -1, cv2.LINE_AA)
        label_at = tuple(np.round(corners.min(axis=0) - (0, 4)).astype(int))
        cv2.putText(out, str(marker_id), label_at, cv2.FONT_HERSHEY_SIMPLEX, 0.45, MARKER, 1, cv2.LINE_AA)
    if not calibration.calibrated:
        cv2.putText(
            out, "NOT CALIBRATED", (20, 30), cv2.FONT_HERSHEY_SIMPLEX, 0.8, (0, 0, 255), 2, cv2.LINE_AA
        )
        return out
    for outline in observation.obstacles:
        cv2.polylines(
            out, [np.round(calibration.to_pixels(outline)).astype(np.int32)], True, OBSTACLE, 1, cv2.LINE_AA
        )
    if occupancy is not None:
        for edge in guard_band_edges(occupancy):
            cv2.polylines(
                out, [np.round(calibration.to_pixels(edge)).astype(np.int32)], True, GUARD, 1, cv2.LINE_AA
            )
    for pose in observation.robots.values():
        tip = (pose.x_m + 0.05 * math.cos(pose.heading_rad), pose.y_m + 0.05 * math.sin(pose.heading_rad))
        start, end = calibration.to_pixels(np.array([[pose.x_m, pose.y_m], tip]))
        cv2.arrowedLine(
            out,
            tuple(np.round(start).astype(int)),
            tuple(np.round(end).astype(int)),
            ROBOT,
            2,
            cv2.LINE_AA,
            tipLength=0.3,
        )
        text = f"{pose.id}: {pose.x_m:.3f}, {pose.y_m:.3f} m, {math.degrees(pose.heading_rad):.1f} deg"
        at = tuple(np.round(start + (12, 28)).astype(int))
        cv2.putText(out, text, at, cv2.FONT_HERSHEY_SIMPLEX, 0.4, TEXT, 1, cv2.LINE_AA)
    cv2.putText(
        out,
        f"calibration: {observation.calibration_source}  {observation.elapsed_ms:.1f} ms",
        (20, 24),
        cv2.FONT_HERSHEY_SIMPLEX,
        0.5,
        TEXT,
        1,
        cv2.LINE_AA,
    )
    return out


def guard_band_edges(occupancy: OccupancyMap) -> list[np.ndarray]:
    """Outlines of the space a robot's centre must not enter, in table metres."""
    blocked = (~occupancy.free).astype(np.uint8)
    contours, _ = cv2.findContours(blocked, cv2.RETR_LIST, cv2.CHAIN_APPROX_SIMPLE)
    res = occupancy.resolution_m
    return [(c.reshape(-1, 2).astype(np.float64) + 0.5) * res for c in contours if len(c) >= 3]
