"""ArUco marker detection: a fast reader for the arena's frames, OpenCV's detector behind it.

The fast reader finds dark quadrilaterals of marker size with one threshold
and one contour pass, fits their edges (:mod:`stack.perception.edges`), reads
the 7 x 7 cells through the fitted corners and looks the 5 x 5 data bits up
in the dictionary's own bit patterns (all four rotations, exact match, border
all dark). It costs a fraction of a millisecond for a frame's few candidates,
where ``cv2.aruco.ArucoDetector`` spends about a millisecond per call even on
a small window, most of it matching candidates against the 1024 markers.
``detect_robust`` runs OpenCV's detector on the whole frame or in windows; the
pipeline falls back to it whenever the fast reader misses a marker it expects.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence

import cv2
import numpy as np

from stack.config.schema import MarkerLayout
from stack.markers import aruco_dictionary
from stack.perception.edges import read_bits, refine_corners

Window = tuple[int, int, int, int]
"""A pixel window (x0, y0, x1, y1), end exclusive."""

MARKER_SIDE_PX = (12.0, 120.0)
"""Marker sizes the fast reader looks for [px]."""
_NEXT = np.array([1, 2, 3, 0])


class MarkerDetector:
    """Markers of the configured dictionary, id -> (4, 2) corners [px] in ArUco order.

    ``refinement``: "edges" fits lines to each marker's outer edges, "subpix"
    is OpenCV's corner search, "none" keeps the corners as found.
    """

    def __init__(self, layout: MarkerLayout, refinement: str = "edges") -> None:
        self.refinement = refinement
        dictionary = aruco_dictionary(layout.dictionary)
        self._lookup = _bit_lookup_named(layout.dictionary)
        params = cv2.aruco.DetectorParameters()
        params.cornerRefinementMethod = (
            cv2.aruco.CORNER_REFINE_SUBPIX if refinement == "subpix" else cv2.aruco.CORNER_REFINE_NONE
        )
        params.adaptiveThreshWinSizeMin = 7
        params.adaptiveThreshWinSizeMax = 17
        params.adaptiveThreshWinSizeStep = 10
        self._robust = cv2.aruco.ArucoDetector(dictionary, params)
        self._dark = np.empty((0, 0), np.uint8)

    # ------------------------------------------------------------ fast path
    def detect(self, gray: np.ndarray, windows: Sequence[Window] | None = None) -> dict[int, np.ndarray]:
        """The fast reader over the whole frame or only over ``windows``."""
        quads = []
        for x0, y0, x1, y1 in windows if windows is not None else [(0, 0, gray.shape[1], gray.shape[0])]:
            quads.extend(_find_quads(gray[y0:y1, x0:x1], (x0, y0), self._scratch(y1 - y0, x1 - x0)))
        if not quads:
            return {}
        # Read the cells through the rough corners, then refine only the markers.
        found = self._decode(gray, np.array(quads))
        if not found:
            return {}
        ids = list(found)
        corners = np.array([found[i] for i in ids])
        if self.refinement == "edges":
            corners = refine_corners(gray, corners)
        elif self.refinement == "subpix":
            corners = _subpix(gray, corners)
        return dict(zip(ids, corners, strict=True))

    def _scratch(self, rows: int, cols: int) -> np.ndarray:
        """A (rows, cols) uint8 buffer for a threshold, kept between frames: a frame-sized
        array allocated anew each time costs more in page faults than thresholding it."""
        if self._dark.shape[0] < rows or self._dark.shape[1] < cols:
            self._dark = np.empty((rows, cols), np.uint8)
        return self._dark[:rows, :cols]

    def _decode(self, gray: np.ndarray, corners: np.ndarray) -> dict[int, np.ndarray]:
        """Markers among the candidate quads, id -> corners put in ArUco order."""
        bits, readable = read_bits(np.ascontiguousarray(gray), np.ascontiguousarray(corners))
        found: dict[int, np.ndarray] = {}
        for k in np.flatnonzero(readable):
            match = self._lookup.get(bits[k].tobytes())
            if match is None:
                continue
            marker_id, rotation = match
            if marker_id not in found:
                found[marker_id] = np.roll(corners[k], rotation, axis=0)
        return found

    # ---------------------------------------------------------- robust path
    def detect_robust(
        self, gray: np.ndarray, windows: Sequence[Window] | None = None
    ) -> dict[int, np.ndarray]:
        """OpenCV's ArucoDetector over the whole frame or only over ``windows``, corners
        refined as configured."""
        found: list[np.ndarray] = []
        found_ids: list[int] = []
        for x0, y0, x1, y1 in windows if windows is not None else [(0, 0, gray.shape[1], gray.shape[0])]:
            corners_px, ids, _ = self._robust.detectMarkers(gray[y0:y1, x0:x1])
            if ids is not None:
                found += [c.reshape(4, 2) + (x0, y0) for c in corners_px]
                found_ids += [int(i) for i in ids.ravel()]
        if not found:
            return {}
        corners = np.array(found, dtype=np.float64)
        if self.refinement == "edges":
            corners = refine_corners(gray, corners)
        out: dict[int, np.ndarray] = {}
        for marker_id, c in zip(found_ids, corners, strict=True):
            out.setdefault(marker_id, c)
        return out


@functools.cache
def _bit_lookup_named(name: str) -> dict[bytes, tuple[int, int]]:
    return _bit_lookup(aruco_dictionary(name))


def _bit_lookup(dictionary: cv2.aruco.Dictionary) -> dict[bytes, tuple[int, int]]:
    """5 x 5 data bits (1 = white), seen in any rotation -> (marker id, rotation).

    A marker whose bits read as ``np.rot90(bits, r)`` through corners c0..c3
    has its own corner 0 at c[-r], so its ArUco-ordered corners are
    ``np.roll(c, r)``.
    """
    lookup: dict[bytes, tuple[int, int]] = {}
    size = dictionary.markerSize
    for marker_id in range(len(dictionary.bytesList)):
        bits = cv2.aruco.Dictionary.getBitsFromByteList(dictionary.bytesList[marker_id : marker_id + 1], size)
        for rotation in range(4):
            lookup.setdefault(np.rot90(bits, rotation).astype(np.uint8).tobytes(), (marker_id, rotation))
    return lookup


def _find_quads(gray: np.ndarray, offset: tuple[int, int], dark: np.ndarray) -> list[np.ndarray]:
    """Dark convex quadrilaterals of marker size, corners clockwise in the image [px].
    ``dark`` is a buffer of ``gray``'s shape for the thresholded image."""
    _, dark = cv2.threshold(gray, fast_otsu(gray), 255, cv2.THRESH_BINARY_INV, dst=dark)
    contours, _ = cv2.findContours(dark, cv2.RETR_LIST, cv2.CHAIN_APPROX_SIMPLE)
    low, high = MARKER_SIDE_PX
    candidates = []
    for contour in contours:
        if len(contour) < 4:
            continue
        _, _, w, h = cv2.boundingRect(contour)
        if not (low <= w <= 1.45 * high and low <= h <= 1.45 * high):
            continue
        quad = cv2.approxPolyDP(contour, 0.06 * cv2.arcLength(contour, True), True)
        if len(quad) == 4 and cv2.isContourConvex(quad):
            candidates.append(quad.reshape(4, 2))
    if not candidates:
        return []
    q = np.array(candidates, dtype=np.float64)  # (M, 4, 2)
    nxt = q[:, _NEXT]
    # shoelace area; with image y down a positive area runs clockwise on screen
    area = 0.5 * (q[..., 0] * nxt[..., 1] - nxt[..., 0] * q[..., 1]).sum(axis=1)
    q = np.where((area < 0)[:, None, None], q[:, ::-1], q)
    sides = np.linalg.norm(q - q[:, _NEXT], axis=2)
    keep = (np.abs(area) >= low * low) & (sides.min(axis=1) >= 0.6 * sides.max(axis=1))
    return list(_outer_corners(q[keep]) + offset)


def fast_otsu(gray: np.ndarray, step: int = 4) -> float:
    """Otsu's threshold of a grid subsample: the histogram of every 16th pixel
    is as bimodal as the whole frame's and costs a tenth as much."""
    sample = np.ascontiguousarray(gray[::step, ::step])
    level, _ = cv2.threshold(sample, 0, 255, cv2.THRESH_BINARY | cv2.THRESH_OTSU)
    return float(level)


def _outer_corners(q: np.ndarray) -> np.ndarray:
    """(M, 4, 2) quads through boundary pixel centres, moved out onto the edge
    (about half a pixel away; a corner by half a diagonal)."""
    centre = q.mean(axis=1, keepdims=True)
    out = q - centre
    return centre + out * (1 + 0.7 / np.maximum(np.linalg.norm(out, axis=2, keepdims=True), 1e-9))


def _subpix(gray: np.ndarray, corners: np.ndarray) -> np.ndarray:
    points = corners.reshape(-1, 1, 2).astype(np.float32)
    criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 30, 0.01)
    cv2.cornerSubPix(gray, points, (3, 3), (-1, -1), criteria)
    return points.reshape(-1, 4, 2).astype(np.float64)
