"""Frame -> Observation: calibration, robot poses and obstacles, from scratch or tracking.

From scratch (``track=False``) every frame is searched whole. Tracking
(``track=True``), the run loop's mode, searches only windows around where each
robot was last seen (the calibration is held between full searches: camera
and reference markers stay put), falls back to the whole frame when one is
missing (and every ``full_search_every`` frames, to pick up new robots and
refresh the calibration),
re-extracts obstacles every ``obstacles_every`` frames, reports robots unseen
for ``lost_after_s`` as lost, and keeps headings continuous across +-pi.
"""

from __future__ import annotations

import math
import time

import cv2
import numpy as np

from stack.config.schema import ArenaConfig
from stack.geometry import wrap_angle
from stack.perception.calibration import TableCalibration
from stack.perception.detector import MarkerDetector, Window
from stack.perception.obstacles import ObstacleExtractor
from stack.perception.types import Observation, RobotPose
from stack.runtime.messages import Frame


def pose_from_corners(marker_id: int, corners_m: np.ndarray, t_s: float) -> RobotPose:
    """A robot pose from its marker's corners in table metres (ArUco order).

    Position: the corners' mean (the square's centre). Heading: the mean of the
    directions the marker's sides give, front edge midpoint minus back edge
    midpoint, and the left-right axis turned by 90 degrees.
    """
    c0, c1, c2, c3 = corners_m
    forward = (c0 + c1) / 2 - (c3 + c2) / 2
    right = (c1 + c2) / 2 - (c0 + c3) / 2
    ahead = forward / np.linalg.norm(forward) + np.array([-right[1], right[0]]) / np.linalg.norm(right)
    centre = corners_m.mean(axis=0)
    return RobotPose(
        id=marker_id,
        x_m=float(centre[0]),
        y_m=float(centre[1]),
        heading_rad=float(math.atan2(ahead[1], ahead[0])),
        t_s=t_s,
    )


class Perception:
    def __init__(self, config: ArenaConfig, track: bool = False, obstacles_every: int = 15) -> None:
        self.config = config
        self.track = track
        self.obstacles_every = obstacles_every
        self.detector = MarkerDetector(config.markers, config.perception.corner_refinement)
        self.calibration = TableCalibration(config)
        self.extractor = ObstacleExtractor(config)
        self._reference_ids = set(config.markers.reference_ids)
        self._expected = {r.id for r in config.scenario.robots}
        if config.perception.fixed_homography is None:
            self._expected |= self._reference_ids
        self._last_px: dict[int, np.ndarray] = {}
        self._last_seen_s: dict[int, float] = {}
        self._unwrapped: dict[int, float] = {}
        self._obstacles: list[np.ndarray] = []
        self._frames = 0

    def process(self, frame: Frame, obstacles: bool = True, *, refresh: bool = False) -> Observation:
        """Everything perception can say about one frame. Tracking, obstacles are extracted
        every ``obstacles_every`` frames unless ``refresh`` asks for them now (a survey)."""
        started = time.perf_counter()
        gray = frame.image if frame.image.ndim == 2 else cv2.cvtColor(frame.image, cv2.COLOR_BGR2GRAY)
        markers = self._find_markers(gray)
        calibrated = self.calibration.update(markers, frame.t_s)
        robots: dict[int, RobotPose] = {}
        if calibrated:
            for marker_id, corners in markers.items():
                if marker_id in self._reference_ids:
                    continue
                pose = pose_from_corners(marker_id, self.calibration.to_table(corners), frame.t_s)
                robots[marker_id] = self._continuous(pose)
                self._last_seen_s[marker_id] = frame.t_s
        for marker_id, corners in markers.items():
            self._last_px[marker_id] = corners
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

    def _find_markers(self, gray: np.ndarray) -> dict[int, np.ndarray]:
        """The fast reader in windows at the last sightings (tracking), then over the
        whole frame; OpenCV's detector when an expected marker is still missing.

        Expected: the reference markers (unless a fixed calibration is used) and
        every robot of the scenario that is not lost.
        """
        lost = self._lost_ids()
        expected = (self._expected | set(self._last_px)) - lost
        periodic = self._frames % self.config.perception.full_search_every == 0
        if self.track and self._last_px and not periodic:
            # The camera and the reference markers stay put: between the periodic
            # full searches the calibration is held and only robots are looked for.
            skip = self._reference_ids if self.calibration.calibrated else set()
            found = self.detector.detect(gray, self._windows(gray.shape, lost | skip))
            if expected - skip <= set(found):
                return found
        found = self.detector.detect(gray)
        if expected <= set(found):
            return found
        if self.track and not periodic and (expected - set(found)) <= lost:
            return found
        return {**self.detector.detect_robust(gray), **found}

    def _lost_ids(self) -> set[int]:
        if not self._last_seen_s:
            return set()
        newest = max(self._last_seen_s.values())
        limit = self.config.perception.lost_after_s
        return {rid for rid, seen in self._last_seen_s.items() if newest - seen > limit}

    def _windows(self, shape: tuple[int, ...], lost: set[int]) -> list[Window]:
        """A window around each marker's last corners, grown by the robots' reach."""
        h, w = shape[:2]
        windows = []
        for marker_id, corners in self._last_px.items():
            if marker_id in lost:
                continue
            side = float(np.linalg.norm(corners[1] - corners[0]))
            reach = side / self.config.markers.robot_marker_m * self.config.perception.track_window_m
            low = corners.min(axis=0)
            high = corners.max(axis=0)
            grow = reach if marker_id not in self._reference_ids else side
            x0, y0 = (np.floor(low - grow)).astype(int)
            x1, y1 = (np.ceil(high + grow)).astype(int)
            windows.append((max(x0, 0), max(y0, 0), min(x1, w), min(y1, h)))
        return windows

    def _continuous(self, pose: RobotPose) -> RobotPose:
        previous = self._unwrapped.get(pose.id)
        unwrapped = (
            pose.heading_rad if previous is None else previous + wrap_angle(pose.heading_rad - previous)
        )
        self._unwrapped[pose.id] = unwrapped
        return RobotPose(
            id=pose.id,
            x_m=pose.x_m,
            y_m=pose.y_m,
            heading_rad=float(wrap_angle(pose.heading_rad)),
            t_s=pose.t_s,
            heading_unwrapped_rad=unwrapped,
        )
