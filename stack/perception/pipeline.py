"""Frame -> Observation: calibration, robot poses and obstacles, from scratch or tracking.

From scratch (``track=False``) every frame is searched whole. Tracking
(``track=True``), the run loop's mode, follows each robot's marker from where
its last two sightings predict it (:mod:`stack.perception.tracking`), searches
windows around the last sightings of those it could not follow, and the whole
frame when one is still missing (and every ``full_search_every`` frames, to
pick up new robots and refresh the calibration; between those the
calibration is held: camera and reference markers stay put). It re-extracts
obstacles every ``obstacles_every`` frames, reports robots unseen for
``lost_after_s`` as lost, and keeps headings continuous across +-pi.

Building a Perception sets OpenCV's thread count for the process
(``perception.opencv_threads``, one by default: see its doc).
"""

from __future__ import annotations

import math
import time

import cv2
import numpy as np

from stack.config.schema import ArenaConfig
from stack.geometry import wrap_angle
from stack.kinematics import DiffDrive
from stack.messages import Frame
from stack.perception.calibration import TableCalibration
from stack.perception.detector import MarkerDetector, Window
from stack.perception.obstacles import ObstacleExtractor
from stack.perception.tracking import MarkerTracker
from stack.perception.types import Observation, RobotPose

EDGE_PX = 2.0
"""A marker read in a window keeps this far from the edges where the window cuts the frame [px]."""
SIDE_TOLERANCE = 0.25
"""A marker read in a window has the mean side of its last sighting within this fraction."""
SQUARENESS = 0.8
"""A marker read in a window has its shortest side at least this fraction of its longest."""


def marker_sides(corners: np.ndarray) -> np.ndarray:
    """The four sides of a marker's (4, 2) corners [px]."""
    return np.linalg.norm(corners - np.roll(corners, -1, axis=0), axis=1)


def pose_from_corners(corners_m: np.ndarray) -> tuple[float, float, float]:
    """A robot's position and heading from its marker's (4, 2) corners in table metres
    (ArUco order): x, y [m] and heading [rad].

    Position: the corners' mean (the square's centre). Heading: the mean of the
    directions the marker's sides give, front edge midpoint minus back edge
    midpoint, and the left-right axis turned by 90 degrees. (Plain floats: for a
    few robots a frame, numpy's per-call cost is most of the work.)
    """
    (x0, y0), (x1, y1), (x2, y2), (x3, y3) = corners_m.tolist()
    fx, fy = x0 + x1 - x3 - x2, y0 + y1 - y3 - y2
    rx, ry = x1 + x2 - x0 - x3, y1 + y2 - y0 - y3
    forward, right = math.hypot(fx, fy), math.hypot(rx, ry)
    ax, ay = fx / forward - ry / right, fy / forward + rx / right
    return (x0 + x1 + x2 + x3) / 4, (y0 + y1 + y2 + y3) / 4, wrap_angle(math.atan2(ay, ax))


class Perception:
    def __init__(self, config: ArenaConfig, track: bool = False, obstacles_every: int = 15) -> None:
        self.config = config
        self.track = track
        if config.perception.opencv_threads:
            cv2.setNumThreads(config.perception.opencv_threads)
        self.obstacles_every = obstacles_every
        self.detector = MarkerDetector(config.markers, config.perception.corner_refinement)
        self.calibration = TableCalibration(config)
        self.extractor = ObstacleExtractor(config)
        self._reference_ids = set(config.markers.reference_ids)
        self._expected = {r.id for r in config.scenario.robots}
        if config.perception.fixed_homography is None:
            self._expected |= self._reference_ids
        self.tracker = MarkerTracker(config.markers.dictionary)
        self._last_seen_s: dict[int, float] = {}
        self._unwrapped: dict[int, float] = {}
        self._obstacles: list[np.ndarray] = []
        self._frames = 0
        self._top_speed_m_s = DiffDrive.from_config(config.robot).max_speed_m_s

    def process(self, frame: Frame, obstacles: bool = True, *, refresh: bool = False) -> Observation:
        """Everything perception can say about one frame. Tracking, obstacles are extracted
        every ``obstacles_every`` frames unless ``refresh`` asks for them now (a survey)."""
        started = time.perf_counter()
        gray = frame.image if frame.image.ndim == 2 else cv2.cvtColor(frame.image, cv2.COLOR_BGR2GRAY)
        markers = self._find_markers(gray, frame.t_s)
        calibrated = self.calibration.update(markers, frame.t_s)
        robots: dict[int, RobotPose] = {}
        ids = [i for i in markers if i not in self._reference_ids]
        if calibrated and ids:
            corners_m = self.calibration.to_table(np.concatenate([markers[i] for i in ids])).reshape(-1, 4, 2)
            for marker_id, corners in zip(ids, corners_m, strict=True):
                robots[marker_id] = self._pose(marker_id, *pose_from_corners(corners), frame.t_s)
                self._last_seen_s[marker_id] = frame.t_s
        self.tracker.saw(markers, frame.t_s)
        if obstacles and calibrated:
            if refresh or not self.track or self._frames % self.obstacles_every == 0 or not self._obstacles:
                self._obstacles = self.extractor.extract(gray, self.calibration, robots.values())
        lost = frozenset(
            rid
            for rid, seen in self._last_seen_s.items()
            if frame.t_s - seen > self.config.perception.lost_after_s
        )
        self._frames += 1
        return Observation(
            t_s=frame.t_s,
            calibrated=calibrated,
            calibration_source=self.calibration.source,
            robots=robots,
            obstacles=list(self._obstacles) if obstacles and calibrated else [],
            markers_px=markers,
            lost=lost,
            elapsed_ms=(time.perf_counter() - started) * 1e3,
        )

    def _find_markers(self, gray: np.ndarray, t_s: float) -> dict[int, np.ndarray]:
        """Tracking, the markers followed from their last sightings, and both readers in
        windows there for the rest; else the fast reader over the whole frame, and
        OpenCV's detector when an expected marker is still missing.

        Expected: the reference markers (unless a fixed calibration is used) and
        every robot of the scenario that is not lost. A marker missing while
        tracking (an occlusion, a hand over the table) is looked for only around
        where it could be: the whole frame is searched at the periodic full
        searches, which also find markers never seen or lost. (Searching it every
        frame until the marker is lost cost a 100-robot frame 18 times the
        tracking.)
        """
        lost = self._lost_ids()
        expected = (self._expected | set(self.tracker.last)) - lost
        periodic = self._frames % self.config.perception.full_search_every == 0
        if self.track and self.tracker.last and not periodic:
            # The camera and the reference markers stay put: between the periodic
            # full searches the calibration is held and only robots are looked for.
            calibrated = self.calibration.calibrated
            wanted = expected - self._reference_ids if calibrated else expected
            found = self.tracker.follow(gray, wanted, t_s)
            for reader in (self.detector.detect, self.detector.detect_robust):
                if wanted <= set(found):
                    return found
                windows = self._windows(gray.shape, wanted - set(found), t_s)
                found = {**self._whole(reader(gray, windows), windows, gray.shape), **found}
            if calibrated or wanted <= set(found):
                return found
        found = self.detector.detect(gray)
        if expected <= set(found):
            return found
        return {**self.detector.detect_robust(gray), **found}

    def _lost_ids(self) -> set[int]:
        if not self._last_seen_s:
            return set()
        newest = max(self._last_seen_s.values())
        limit = self.config.perception.lost_after_s
        return {rid for rid, seen in self._last_seen_s.items() if newest - seen > limit}

    def _windows(self, shape: tuple[int, ...], ids: set[int], t_s: float) -> list[Window]:
        """A window around the last corners of each of ``ids`` seen before: grown by
        ``track_window_m`` and how far the robot could have driven since, at its top
        speed; a reference marker's by its side."""
        h, w = shape[:2]
        windows = []
        for marker_id in ids & self.tracker.last.keys():
            sighting = self.tracker.last[marker_id]
            corners = sighting.corners
            side = float(np.linalg.norm(corners[1] - corners[0]))
            if marker_id in self._reference_ids:
                grow = side
            else:
                reach_m = self.config.perception.track_window_m + self._top_speed_m_s * (t_s - sighting.t_s)
                grow = side / self.config.markers.robot_marker_m * reach_m
            x0, y0 = (np.floor(corners.min(axis=0) - grow)).astype(int)
            x1, y1 = (np.ceil(corners.max(axis=0) + grow)).astype(int)
            windows.append((max(x0, 0), max(y0, 0), min(x1, w), min(y1, h)))
        return windows

    def _whole(
        self, read: dict[int, np.ndarray], windows: list[Window], shape: tuple[int, ...]
    ) -> dict[int, np.ndarray]:
        """The markers read in windows that are whole: each inside a window, clear of the
        edges where that window cuts the frame, and of the side its last sighting had (the
        camera looks straight down: a marker keeps its size). A window's edge cuts the
        markers beside it, and the fast reader read a marker so cut, in another robot's
        window, as a hidden robot's (a soak's robot, occluded, was driven for half a second)."""
        h, w = shape[:2]
        inner = [
            (
                np.array([x0 + EDGE_PX if x0 > 0 else -np.inf, y0 + EDGE_PX if y0 > 0 else -np.inf]),
                np.array([x1 - EDGE_PX if x1 < w else np.inf, y1 - EDGE_PX if y1 < h else np.inf]),
            )
            for x0, y0, x1, y1 in windows
        ]
        kept = {}
        for marker_id, corners in read.items():
            if not any((corners >= low).all() and (corners <= high).all() for low, high in inner):
                continue
            last = self.tracker.last.get(marker_id)
            if last is not None:
                sides = marker_sides(corners)
                if abs(sides.mean() / marker_sides(last.corners).mean() - 1.0) > SIDE_TOLERANCE:
                    continue
                if sides.min() < SQUARENESS * sides.max():
                    continue
            kept[marker_id] = corners
        return kept

    def _pose(self, marker_id: int, x_m: float, y_m: float, heading_rad: float, t_s: float) -> RobotPose:
        """A robot's pose, its heading also made continuous with the one seen before."""
        previous = self._unwrapped.get(marker_id)
        unwrapped = heading_rad if previous is None else previous + wrap_angle(heading_rad - previous)
        self._unwrapped[marker_id] = unwrapped
        return RobotPose(marker_id, x_m, y_m, heading_rad, t_s, heading_unwrapped_rad=unwrapped)
