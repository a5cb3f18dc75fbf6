"""The twin's overhead camera: a pinhole over the table, optionally tilted and
rolled, seen through the config's lens (:class:`stack.camera.Lens`: OpenCV's
model, fx, fy, cx, cy, k1, k2, p1, p2, k3).

Pixel coordinates follow OpenCV: pixel (col, row) has its centre at the
integer point (col, row). The table plane z = 0 maps to undistorted pixels by
the homography :attr:`CameraModel.homography`; distortion, when on, bends that
image afterwards.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from stack.camera import Lens
from stack.config.schema import CameraConfig


def _rot_x(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _rot_y(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


class CameraModel:
    def __init__(self, config: CameraConfig) -> None:
        self.config = config
        self.size = (config.width_px, config.height_px)
        self.lens = Lens(config)
        # World -> camera for a camera looking straight down, image up = world +y;
        # then the optical axis tilted about the world axes and the image rolled.
        looking_down = np.diag([1.0, -1.0, -1.0])
        tilt = _rot_x(math.radians(config.tilt_x_deg)) @ _rot_y(math.radians(config.tilt_y_deg))
        self.R = _rot_z(math.radians(config.roll_deg)) @ looking_down @ tilt.T
        self.center_m = np.array([*config.center_xy_m, config.height_m])
        t = -self.R @ self.center_m
        H = self.lens.K @ np.column_stack([self.R[:, 0], self.R[:, 1], t])
        self.homography = H / H[2, 2]
        """Table metres (x, y, 1) -> undistorted pixels."""

    def world_to_undistorted(self, points_m: np.ndarray) -> np.ndarray:
        """(N, 2) table points [m] -> (N, 2) pixels before lens distortion."""
        p = np.asarray(points_m, dtype=float).reshape(-1, 2)
        q = p @ self.homography[:, :2].T + self.homography[:, 2]
        return q[:, :2] / q[:, 2:3]

    def project(self, points_m: np.ndarray) -> np.ndarray:
        """(N, 2) table points [m] -> (N, 2) pixels in the delivered image."""
        return self.lens.distort(self.world_to_undistorted(points_m))

    def pixel_to_world(self, pixels: np.ndarray) -> np.ndarray:
        """(N, 2) delivered pixels -> (N, 2) table points [m] (the inverse of :meth:`project`)."""
        px = self.lens.undistort(pixels).reshape(-1, 1, 2)
        return cv2.perspectiveTransform(px, np.linalg.inv(self.homography)).reshape(-1, 2)

    def distortion_maps(self) -> tuple[np.ndarray, np.ndarray] | None:
        """remap() tables taking the undistorted rendering to the distorted image."""
        w, h = self.size
        source = self.lens.undistortion_source(w, h)
        if source is None:
            return None
        return cv2.convertMaps(source, None, cv2.CV_16SC2)  # type: ignore[call-overload]
