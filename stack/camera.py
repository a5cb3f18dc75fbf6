"""The camera's lens as the config describes it (both backends): OpenCV's pinhole model
with radial (k1, k2, k3) and tangential (p1, p2) distortion.

Pixel coordinates follow OpenCV: pixel (col, row) has its centre at the
integer point (col, row). "Undistorted" pixels are where an ideal pinhole
with the same camera matrix would put a point; the table homography maps
those, and :class:`Lens` moves points between them and the delivered image.
Points are moved, never whole images: perception undistorts the few dozen
corners and outline points it finds, not the frame.
"""

from __future__ import annotations

import cv2
import numpy as np

from stack.config.schema import CameraConfig

UNDISTORT_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 30, 1e-12)
"""OpenCV's inversion of the distortion, iterated to convergence: its default five steps
leave a tenth of a pixel in the corners of a strongly distorted lens, thirty reach 1e-9 px."""


class Lens:
    """Camera matrix ``K`` and distortion ``dist`` (k1, k2, p1, p2, k3) of a camera config."""

    def __init__(self, config: CameraConfig) -> None:
        fx, fy = config.focal_px()
        cx, cy = config.principal_point_px()
        self.K = np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])
        self.dist = np.array([config.k1, config.k2, config.p1, config.p2, config.k3], dtype=float)
        self.distorted = bool(np.any(self.dist))
        """Whether the lens bends the image at all (else both mappings are the identity)."""

    def distort(self, undistorted_px: np.ndarray) -> np.ndarray:
        """(N, 2) undistorted pixels -> (N, 2) pixels in the delivered image (exact)."""
        p = np.asarray(undistorted_px, dtype=np.float64).reshape(-1, 2)
        if not self.distorted:
            return p
        (fx, _, cx), (_, fy, cy), _ = self.K
        k1, k2, p1, p2, k3 = self.dist
        x = (p[:, 0] - cx) / fx
        y = (p[:, 1] - cy) / fy
        r2 = x * x + y * y
        radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
        xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
        yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
        return np.column_stack([xd * fx + cx, yd * fy + cy])

    def undistort(self, pixels: np.ndarray) -> np.ndarray:
        """(N, 2) delivered pixels -> (N, 2) undistorted pixels (the inverse of :meth:`distort`)."""
        p = np.asarray(pixels, dtype=np.float64).reshape(-1, 2)
        if not self.distorted or len(p) == 0:
            return p
        out = cv2.undistortPoints(
            p.reshape(-1, 1, 2), self.K, self.dist, R=np.eye(3), P=self.K, criteria=UNDISTORT_CRITERIA
        )
        return out.reshape(-1, 2)

    def undistortion_source(self, width_px: int, height_px: int) -> np.ndarray | None:
        """For every pixel of a delivered (height, width) image, the undistorted pixel it
        shows, (height, width, 2) float32: the remap() table that bends an ideal pinhole's
        rendering into this lens's image. None for a lens without distortion."""
        if not self.distorted:
            return None
        cols, rows = np.meshgrid(
            np.arange(width_px, dtype=np.float64), np.arange(height_px, dtype=np.float64)
        )
        grid = np.stack([cols, rows], axis=-1).reshape(-1, 2)
        return self.undistort(grid).reshape(height_px, width_px, 2).astype(np.float32)
