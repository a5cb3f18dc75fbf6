"""The twin's overhead camera: a pinhole over the table, optionally tilted,
rolled and radially distorted (OpenCV's model).

Pixel coordinates follow OpenCV: pixel (col, row) has its centre at the
integer point (col, row). The table plane z = 0 maps to undistorted pixels by
the homography :attr:`CameraModel.homography`; distortion, when on, bends that
image afterwards.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from stack.camera import intrinsics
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
        self.K, self.dist = intrinsics(config)
        # World -> camera for a camera looking straight down, image up = world +y;
        # then the optical axis tilted about the world axes and the image rolled.
        looking_down = np.diag([1.0, -1.0, -1.0])
        tilt = _rot_x(math.radians(config.tilt_x_deg)) @ _rot_y(math.radians(config.tilt_y_deg))
        self.R = _rot_z(math.radians(config.roll_deg)) @ looking_down @ tilt.T
        self.center_m = np.array([*config.center_xy_m, config.height_m])
        t = -self.R @ self.center_m
        H = self.K @ np.column_stack([self.R[:, 0], self.R[:, 1], t])
        self.homography = H / H[2, 2]
        """Table metres (x, y, 1) -> undistorted pixels."""
        self.distorted = bool(config.k1 or config.k2)

    def world_to_undistorted(self, points_m: np.ndarray) -> np.ndarray:
        """(N, 2) table points [m] -> (N, 2) pixels before lens distortion."""
        p = np.asarray(points_m, dtype=float).reshape(-1, 2)
        q = p @ self.homography[:, :2].T + self.homography[:, 2]
        return q[:, :2] / q[:, 2:3]

    def project(self, points_m: np.ndarray) -> np.ndarray:
        """(N, 2) table points [m] -> (N, 2) pixels in the delivered image."""
        undistorted = self.world_to_undistorted(points_m)
        if not self.distorted:
            return undistorted
        normalised = cv2.undistortPoints(undistorted.reshape(-1, 1, 2), self.K, None)
        distorted, _ = cv2.projectPoints(
            np.concatenate([normalised.reshape(-1, 2), np.ones((len(undistorted), 1))], axis=1),
            np.zeros(3),
            np.zeros(3),
            self.K,
            self.dist,
        )
        return distorted.reshape(-1, 2)

    def pixel_to_world(self, pixels: np.ndarray) -> np.ndarray:
        """(N, 2) delivered pixels -> (N, 2) table points [m] (the inverse of :meth:`project`)."""
        px = np.asarray(pixels, dtype=float).reshape(-1, 1, 2)
        if self.distorted:
            px = cv2.undistortPoints(px, self.K, self.dist, P=self.K)
        return cv2.perspectiveTransform(px, np.linalg.inv(self.homography)).reshape(-1, 2)

    def distortion_maps(self) -> tuple[np.ndarray, np.ndarray] | None:
        """remap() tables taking the undistorted rendering to the distorted image."""
        if not self.distorted:
            return None
        w, h = self.size
        cols, rows = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
        grid = np.stack([cols, rows], axis=-1).reshape(-1, 1, 2)
        source = cv2.undistortPoints(grid, self.K, self.dist, P=self.K).reshape(h, w, 2)
        return cv2.convertMaps(source.astype(np.float32), None, cv2.CV_16SC2)  # type: ignore[call-overload]
