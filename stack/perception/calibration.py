"""The pixel <-> table homography, from the reference markers or from config."""

from __future__ import annotations

import math

import cv2
import numpy as np

from stack.camera import Lens
from stack.config.schema import ArenaConfig
from stack.markers import reference_marker_corners


class TableCalibration:
    """Maps image pixels to table metres and back.

    Each frame with two or more reference markers in view gives a fresh
    homography fitted to all their corners (lens distortion, when the camera
    config has it, is removed first). When they are hidden, the last good one
    is held for ``calibration_hold_s``; a ``fixed_homography`` in config is used
    instead of markers altogether.
    """

    def __init__(self, config: ArenaConfig) -> None:
        self._reference = reference_marker_corners(config)
        self._centre_m = np.array([config.table.width_m, config.table.height_m]) / 2
        self.lens = Lens(config.camera)
        self._hold_s = config.perception.calibration_hold_s
        fixed = config.perception.fixed_homography
        self._fixed = np.array(fixed, dtype=float) if fixed is not None else None
        self.homography: np.ndarray | None = self._fixed
        """Undistorted pixels (x, y, 1) -> table metres."""
        self._inverse: np.ndarray | None = None if self._fixed is None else np.linalg.inv(self._fixed)
        self._fitted_s = -math.inf
        self.source = "fixed" if self._fixed is not None else "none"
        self.markers_used = 0

    def update(self, markers_px: dict[int, np.ndarray], t_s: float) -> bool:
        """Take this frame's markers; returns whether the frame is calibrated."""
        if self._fixed is not None:
            return True
        seen = [i for i in self._reference if i in markers_px]
        if len(seen) >= 2:
            pixels = self.lens.undistort(np.concatenate([markers_px[i] for i in seen]))
            table = np.concatenate([self._reference[i] for i in seen])
            H, _ = cv2.findHomography(pixels, table, 0)
            if H is not None:
                self.homography = H / H[2, 2]
                self._inverse = np.linalg.inv(self.homography)
                self._fitted_s = t_s
                self.source = "markers"
                self.markers_used = len(seen)
                return True
        if self.homography is not None and t_s - self._fitted_s <= self._hold_s:
            self.source = "held"
            return True
        self.source = "none"
        self.homography = None
        self._inverse = None
        return False

    @property
    def calibrated(self) -> bool:
        return self.homography is not None

    @property
    def table_to_pixels(self) -> np.ndarray | None:
        """Table metres (x, y, 1) -> undistorted pixels, while calibrated."""
        return self._inverse

    def to_table(self, pixels: np.ndarray) -> np.ndarray:
        """(N, 2) image pixels -> (N, 2) table metres."""
        if self.homography is None:
            raise RuntimeError("the table is not calibrated: no reference markers and no fixed homography")
        p = self.lens.undistort(pixels)
        q = p @ self.homography[:, :2].T + self.homography[:, 2]
        return q[:, :2] / q[:, 2:3]

    def to_pixels(self, points_m: np.ndarray) -> np.ndarray:
        """(N, 2) table metres -> (N, 2) image pixels."""
        if self._inverse is None:
            raise RuntimeError("the table is not calibrated: no reference markers and no fixed homography")
        p = np.asarray(points_m, dtype=np.float64).reshape(-1, 2)
        q = p @ self._inverse[:, :2].T + self._inverse[:, 2]
        return self.lens.distort(q[:, :2] / q[:, 2:3])

    def px_per_m(self) -> float:
        """The image scale near the table centre [px/m] (for sizes in pixels)."""
        a, b = self.to_pixels(np.array([self._centre_m, self._centre_m + (0.01, 0.0)]))
        return float(np.linalg.norm(b - a) / 0.01)
