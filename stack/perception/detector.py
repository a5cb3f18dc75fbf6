"""ArUco marker detection with precise corners, over the whole frame or windows of it."""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np

from stack.config.schema import MarkerLayout
from stack.markers import aruco_dictionary
from stack.perception.edges import refine_corners

Window = tuple[int, int, int, int]
"""A pixel window (x0, y0, x1, y1), end exclusive."""


class MarkerDetector:
    """OpenCV's ArucoDetector for DICT_ARUCO_ORIGINAL, corners refined as configured.

    ``refinement``: "edges" fits lines to each marker's outer edges
    (:mod:`stack.perception.edges`), "subpix" is OpenCV's corner search,
    "none" keeps the detector's corners.
    """

    def __init__(self, layout: MarkerLayout, refinement: str = "edges") -> None:
        params = cv2.aruco.DetectorParameters()
        params.cornerRefinementMethod = (
            cv2.aruco.CORNER_REFINE_SUBPIX if refinement == "subpix" else cv2.aruco.CORNER_REFINE_NONE
        )
        # Markers are 25..60 px across here: two threshold windows cover them,
        # and contours much smaller or larger than a marker are not candidates.
        params.adaptiveThreshWinSizeMin = 7
        params.adaptiveThreshWinSizeMax = 17
        params.adaptiveThreshWinSizeStep = 10
        params.minMarkerPerimeterRate = 0.04
        params.maxMarkerPerimeterRate = 0.4
        self._detector = cv2.aruco.ArucoDetector(aruco_dictionary(layout.dictionary), params)
        self.refinement = refinement

    def detect(self, gray: np.ndarray, windows: Sequence[Window] | None = None) -> dict[int, np.ndarray]:
        """Markers found, id -> (4, 2) corners [px] in ArUco order.

        With ``windows``, only those parts of the frame are searched. A marker
        id seen twice keeps its first sighting.
        """
        ids: list[int] = []
        corners: list[np.ndarray] = []
        for x0, y0, x1, y1 in windows if windows is not None else [(0, 0, gray.shape[1], gray.shape[0])]:
            found, found_ids, _ = self._detector.detectMarkers(gray[y0:y1, x0:x1])
            if found_ids is None:
                continue
            for c, marker_id in zip(found, found_ids.ravel(), strict=True):
                if int(marker_id) not in ids:
                    ids.append(int(marker_id))
                    corners.append(c.reshape(4, 2).astype(np.float64) + (x0, y0))
        if not ids:
            return {}
        stacked = np.array(corners)
        if self.refinement == "edges":
            stacked = refine_corners(gray, stacked)
        return dict(zip(ids, stacked, strict=True))
