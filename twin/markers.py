"""Images of what the camera sees on top of robots and in the table corners,
drawn to the layout contract of :mod:`stack.markers`."""

from __future__ import annotations

import cv2
import numpy as np

from stack.config.schema import ArenaConfig
from stack.markers import ARUCO_CELLS, aruco_dictionary
from twin.settings import twin_settings


def marker_image(dictionary: cv2.aruco.Dictionary, marker_id: int, cell_px: int) -> np.ndarray:
    """The marker as a square uint8 image with ``cell_px`` pixels per cell."""
    return cv2.aruco.generateImageMarker(dictionary, marker_id, ARUCO_CELLS * cell_px)


class RobotTop:
    """The top view of one robot as a patch image, and the map patch pixels -> robot frame.

    Patch pixel (u, v), with u to the right and v down, is the point
    x_r = (c - v) / s ahead of and y_r = (c - u) / s left of the robot's
    reference point, c = (P - 1) / 2 and s the patch's pixels per metre: the
    patch's top edge faces the robot's heading.
    """

    def __init__(self, config: ArenaConfig, robot_id: int, px_per_m: float, cell_px: int = 16) -> None:
        """Draw the top sharp at ``cell_px`` pixels per marker cell, then area-average it
        down to ``px_per_m`` (about the camera's scale): warping that smooth patch with
        bilinear interpolation then renders the marker without aliasing."""
        look, robot, markers = twin_settings(config).look, config.robot, config.markers
        sharp_px_per_m = ARUCO_CELLS * cell_px / markers.robot_marker_m
        sharp_side = int(round(robot.body_size_m * sharp_px_per_m))
        paper = int(round(robot.marker_paper_m * sharp_px_per_m))
        marker = marker_image(aruco_dictionary(markers.dictionary), robot_id, cell_px)
        sharp = np.full((sharp_side, sharp_side), look.robot_body, np.uint8)
        p0 = (sharp_side - paper) // 2
        sharp[p0 : p0 + paper, p0 : p0 + paper] = look.paper
        m0 = (sharp_side - marker.shape[0]) // 2
        sharp[m0 : m0 + marker.shape[0], m0 : m0 + marker.shape[0]] = marker

        side = max(int(round(robot.body_size_m * px_per_m)), 8)
        self.image = cv2.resize(sharp, (side, side), interpolation=cv2.INTER_AREA)
        self.px_per_m = side / robot.body_size_m
        c = (side - 1) / 2
        s = 1.0 / self.px_per_m
        self.patch_to_robot = np.array([[0.0, -s, c * s], [-s, 0.0, c * s], [0.0, 0.0, 1.0]])
