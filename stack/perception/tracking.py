"""Following known markers from frame to frame without searching for them.

Between two frames a robot's marker moves a pixel or two. The tracker
predicts each marker's corners from its last two sightings (constant
velocity of every corner), fits the marker's edges from there and checks
that its cells still read as its id (:func:`stack.perception.edges.track_quads`).
A marker that does not (it turned or sped up more than the prediction
allows, it is hidden, the fit fails) is left to the pipeline's window
search, so tracking never reports a marker the search would not.
"""

from __future__ import annotations

import functools
from collections.abc import Iterable
from dataclasses import dataclass

import cv2
import numpy as np

from stack.markers import aruco_dictionary
from stack.perception.edges import ACROSS_PX, ALONG, track_quads

MAX_GAP_S = 0.25
"""Sightings further apart than this give no velocity: the prediction is the last corners."""


@dataclass(frozen=True, slots=True)
class Sighting:
    corners: np.ndarray
    """(4, 2) refined corners in pixels, ArUco order."""
    t_s: float


class MarkerTracker:
    """The last two sightings of every marker, and the markers followed from them."""

    def __init__(self, dictionary: str) -> None:
        self.dictionary = dictionary
        self.last: dict[int, Sighting] = {}
        self._previous: dict[int, Sighting] = {}
        self.followed = 0
        """Markers found where they were predicted, over all frames."""
        self.missed = 0
        """Markers looked for there and left to the search."""

    def saw(self, markers: dict[int, np.ndarray], t_s: float) -> None:
        """Record a frame's markers (id -> (4, 2) corners) taken at ``t_s``."""
        for marker_id, corners in markers.items():
            last = self.last.get(marker_id)
            if last is not None and last.t_s < t_s:
                self._previous[marker_id] = last
            self.last[marker_id] = Sighting(corners, t_s)

    def predict(self, marker_id: int, t_s: float) -> np.ndarray:
        """Where a marker's corners should be at ``t_s``: (4, 2) pixels."""
        last = self.last[marker_id]
        previous = self._previous.get(marker_id)
        if previous is None or last.t_s - previous.t_s > MAX_GAP_S:
            return last.corners
        ratio = (t_s - last.t_s) / (last.t_s - previous.t_s)
        return last.corners + ratio * (last.corners - previous.corners)

    def follow(self, gray: np.ndarray, ids: Iterable[int], t_s: float) -> dict[int, np.ndarray]:
        """The markers among ``ids`` found where they were predicted, id -> (4, 2) corners."""
        wanted = [i for i in ids if i in self.last]
        if not wanted:
            return {}
        predicted = np.array([self.predict(i, t_s) for i in wanted], dtype=np.float64)
        bits = np.array([_marker_bits(self.dictionary, i) for i in wanted], dtype=np.uint8)
        corners, kept = track_quads(np.ascontiguousarray(gray), predicted, bits, ALONG, ACROSS_PX)
        self.followed += int(kept.sum())
        self.missed += len(wanted) - int(kept.sum())
        return {i: corners[k] for k, i in enumerate(wanted) if kept[k]}


@functools.cache
def _marker_bits(dictionary: str, marker_id: int) -> np.ndarray:
    """A marker's 5 x 5 data bits (1 = light) as read through its ArUco-ordered corners."""
    aruco = aruco_dictionary(dictionary)
    bits = cv2.aruco.Dictionary.getBitsFromByteList(
        aruco.bytesList[marker_id : marker_id + 1], aruco.markerSize
    )
    return np.ascontiguousarray(bits, dtype=np.uint8)
