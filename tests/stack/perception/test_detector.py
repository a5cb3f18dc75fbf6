"""The fast marker reader against OpenCV's ArUco detector: same ids, same corners, same order."""

from __future__ import annotations

import cv2
import numpy as np

from stack.config import load_config
from stack.markers import robot_marker_corners
from stack.perception.detector import MarkerDetector
from twin.renderer import SyntheticCamera

CONFIG = load_config("four_robots")


def test_fast_reader_agrees_with_opencv_on_ids_corner_order_and_position():
    ids = [r.id for r in CONFIG.scenario.robots]
    camera = SyntheticCamera(CONFIG, ids)
    reader = MarkerDetector(CONFIG.markers, refinement="edges")
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    opencv = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_ARUCO_ORIGINAL), params)
    rng = np.random.default_rng(5)
    for _ in range(8):
        poses = np.array([[*r.start_xy_m, 0.0] for r in CONFIG.scenario.robots])
        poses[:, 2] = rng.uniform(-np.pi, np.pi, len(ids))
        image = camera.render(poses)
        fast = reader.detect(image)
        corners, found_ids, _ = opencv.detectMarkers(image)
        reference = {int(i): c.reshape(4, 2) for c, i in zip(corners, found_ids.ravel(), strict=True)}
        assert set(fast) == set(reference) == {*ids, 100, 101, 102, 103}
        for marker_id, c in reference.items():
            assert np.abs(fast[marker_id] - c).max() < 2.5, marker_id  # same corner 0, same order
        for k, rid in enumerate(ids):
            true_px = camera.model.project(robot_marker_corners(*poses[k], CONFIG.markers.robot_marker_m))
            assert np.abs(fast[rid] - true_px).max() < 0.3, rid


def test_nothing_is_read_from_a_table_without_markers():
    config = CONFIG.model_copy(
        update={"markers": CONFIG.markers.model_copy(update={"reference_marker_m": 0.0001})}
    )
    image = SyntheticCamera(config, []).render(np.zeros((0, 3)))
    assert MarkerDetector(CONFIG.markers).detect(image) == {}
    assert MarkerDetector(CONFIG.markers).detect_robust(image) == {}


def test_edge_refinement_beats_the_detector_corners_on_heading():
    ids = [r.id for r in CONFIG.scenario.robots]
    camera = SyntheticCamera(CONFIG, ids)
    rng = np.random.default_rng(9)
    errors = {"none": [], "edges": []}
    readers = {name: MarkerDetector(CONFIG.markers, refinement=name) for name in errors}
    for _ in range(10):
        poses = np.array([[*r.start_xy_m, 0.0] for r in CONFIG.scenario.robots])
        poses[:, 2] = rng.uniform(-np.pi, np.pi, len(ids))
        image = camera.render(poses)
        for name, reader in readers.items():
            found = reader.detect(image)
            for k, rid in enumerate(ids):
                c = camera.model.pixel_to_world(found[rid])
                front = (c[0] + c[1]) / 2 - (c[2] + c[3]) / 2
                error = np.angle(np.exp(1j * (np.arctan2(front[1], front[0]) - poses[k, 2])))
                errors[name].append(abs(np.degrees(error)))
    assert np.percentile(errors["edges"], 95) < 0.3
    assert np.percentile(errors["edges"], 95) < 0.5 * np.percentile(errors["none"], 95)


def test_opencv_reader_in_windows_gives_the_whole_frames_corners():
    """Windows around two of the robots: just those two, at the same frame pixels."""
    ids = [r.id for r in CONFIG.scenario.robots]
    camera = SyntheticCamera(CONFIG, ids)
    image = camera.render(np.array([[*r.start_xy_m, 0.3 * k] for k, r in enumerate(CONFIG.scenario.robots)]))
    reader = MarkerDetector(CONFIG.markers)
    whole = reader.detect_robust(image)
    windows = []
    for rid in ids[:2]:
        (x0, y0), (x1, y1) = whole[rid].min(axis=0) - 30, whole[rid].max(axis=0) + 30
        windows.append((int(x0), int(y0), int(x1), int(y1)))
    found = reader.detect_robust(image, windows)
    assert set(found) == set(ids[:2])
    for rid in ids[:2]:
        assert np.abs(found[rid] - whole[rid]).max() < 0.05
