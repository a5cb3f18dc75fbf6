"""Views of the board taken from a live camera: a view is taken when the board has been
held still, and only when it adds something (a part of the frame, a distance, a tilt)
that the views taken so far lack; the operator is told which parts still need one."""

from __future__ import annotations

import math

import cv2
import numpy as np

from stack.perception.lens_calibration import BoardFinder, BoardView, Coverage, Rejection

STEADY_PX = 0.5
"""The board is still when no corner moved more than this since the last frame [px]..."""
STEADY_FRAMES = 3
"""... over this many frames in a row (a view blurred by motion would bias the lens)."""
NEW_PLACE = 0.1
"""A view is new if its board's centre is this fraction of the frame's diagonal from every
view taken, ..."""
NEW_SCALE = 1.3
"""... or it is this many times larger or smaller than each one near it, ..."""
NEW_TILT = 0.15
"""... or it is tilted differently by this much (the board's perspective, per board size)."""


class ViewCollector:
    def __init__(self, finder: BoardFinder, size: tuple[int, int]) -> None:
        self.finder = finder
        self.size = size
        self.views: list[BoardView] = []
        self.last_rejection: Rejection | None = None
        self._previous: BoardView | None = None
        self._steady = 0
        self._signatures: list[tuple[np.ndarray, float, np.ndarray]] = []

    def offer(self, image: np.ndarray, name: str) -> BoardView | None:
        """Look at one frame; returns the view it completes, if it completes a new one."""
        found = self.finder.find(image, name)
        if isinstance(found, Rejection):
            self.last_rejection = found
            self._previous, self._steady = None, 0
            return None
        self.last_rejection = None
        self._steady = self._steady + 1 if self._still(found) else 1
        self._previous = found
        if self._steady < STEADY_FRAMES:
            return None
        signature = self._signature(found)
        if not self._adds_something(found, signature):
            return None
        self.views.append(found)
        self._signatures.append(signature)
        self._steady = 0
        return found

    def coverage(self) -> Coverage:
        return Coverage.of(self.views, self.size)

    def _still(self, view: BoardView) -> bool:
        previous = self._previous
        if previous is None or previous.object_points.shape != view.object_points.shape:
            return False
        if not np.array_equal(previous.object_points, view.object_points):
            return False
        return float(np.abs(previous.image_points - view.image_points).max()) < STEADY_PX

    def _signature(self, view: BoardView) -> tuple[np.ndarray, float, np.ndarray]:
        """Where the board is (its corners' centre), how large (their spread) and how tilted
        (the perspective row of its board -> image homography, per board size)."""
        points = view.image_points.astype(np.float64)
        spread = float(np.sqrt(np.linalg.det(np.cov(points.T)) + 1e-12))
        H, _ = cv2.findHomography(view.object_points[:, :2].astype(np.float64), points, 0)
        width, height = self.finder.spec.size_m
        tilt = np.zeros(2) if H is None else H[2, :2] / H[2, 2] * math.hypot(width, height)
        return points.mean(axis=0), spread, tilt

    def _adds_something(self, view: BoardView, signature: tuple[np.ndarray, float, np.ndarray]) -> bool:
        if not self.views:
            return True
        if Coverage.of([view], self.size).covered - self.coverage().covered:
            return True
        centre, spread, tilt = signature
        diagonal = math.hypot(*self.size)
        for taken_centre, taken_spread, taken_tilt in self._signatures:
            near = float(np.linalg.norm(centre - taken_centre)) < NEW_PLACE * diagonal
            alike = abs(math.log(spread / taken_spread)) < math.log(NEW_SCALE)
            same_tilt = float(np.linalg.norm(tilt - taken_tilt)) < NEW_TILT
            if near and alike and same_tilt:
                return False
        return True
