"""Where the markers are on the table: the contract between renderer and perception.

A robot's marker is centred on its reference point with its top edge (ArUco
corners 0 -> 1) facing the robot's heading. Reference markers stand upright
(top edge towards +y) with their centres ``reference_inset_m`` in from the
lower-left, lower-right, upper-right and upper-left table corners.
"""

from __future__ import annotations

import cv2
import numpy as np

from stack.config.schema import ArenaConfig

ARUCO_CELLS = 7
"""DICT_ARUCO_ORIGINAL markers are 5 x 5 data cells plus a one-cell black border."""


def aruco_dictionary(name: str) -> cv2.aruco.Dictionary:
    return cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, name))


def reference_marker_corners(config: ArenaConfig) -> dict[int, np.ndarray]:
    """Each reference marker's four corners in ArUco order (top-left, top-right,
    bottom-right, bottom-left as seen from above with +y up), in table metres."""
    table, markers = config.table, config.markers
    inset, half = markers.reference_inset_m, markers.reference_marker_m / 2
    centres = [
        (inset, inset),
        (table.width_m - inset, inset),
        (table.width_m - inset, table.height_m - inset),
        (inset, table.height_m - inset),
    ]
    square = np.array([[-half, half], [half, half], [half, -half], [-half, -half]])
    return {
        marker_id: np.asarray(centre) + square
        for marker_id, centre in zip(markers.reference_ids, centres, strict=True)
    }


def robot_marker_corners(x_m: float, y_m: float, heading_rad: float, side_m: float) -> np.ndarray:
    """A robot marker's four corners in ArUco order, in table metres."""
    half = side_m / 2
    local = np.array([[half, half], [half, -half], [-half, -half], [-half, half]])  # front-left first
    c, s = np.cos(heading_rad), np.sin(heading_rad)
    return local @ np.array([[c, s], [-s, c]]) + (x_m, y_m)
