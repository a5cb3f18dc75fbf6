"""Table calibration: from any two reference markers, held while they are hidden, or fixed."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from stack.config import load_config
from stack.markers import reference_marker_corners
from stack.messages import Frame
from stack.perception.pipeline import Perception
from tests.conftest import build_config
from twin.renderer import SyntheticCamera
from twin.settings import twin_settings

CONFIG = load_config("four_robots")
POSES = np.array([[*r.start_xy_m, 0.5] for r in CONFIG.scenario.robots])


def frame_without(renderer, hidden_ids, t_s=0.0, config=CONFIG):
    """A frame with some reference markers covered by a sheet of table-coloured paper."""
    image = renderer.render(POSES).copy()
    for marker_id, corners in reference_marker_corners(config).items():
        if marker_id in hidden_ids:
            centre = corners.mean(axis=0)
            sheet = renderer.model.project(centre + (corners - centre) * 1.6)
            cv2.fillPoly(image, [np.round(sheet).astype(np.int32)], twin_settings(config).look.table)
    return Frame(image, t_s, int(t_s * 30))


def position_errors_mm(observation):
    return [
        np.hypot(observation.robots[r.id].x_m - POSES[k, 0], observation.robots[r.id].y_m - POSES[k, 1]) * 1e3
        for k, r in enumerate(CONFIG.scenario.robots)
    ]


@pytest.mark.parametrize("visible", [(100, 102), (101, 103), (100, 101), (102, 103)])
def test_any_two_reference_markers_calibrate_the_table(visible):
    renderer = SyntheticCamera(CONFIG, [r.id for r in CONFIG.scenario.robots])
    hidden = set(CONFIG.markers.reference_ids) - set(visible)
    observation = Perception(CONFIG).process(frame_without(renderer, hidden))
    assert observation.calibrated and observation.calibration_source == "markers"
    assert max(position_errors_mm(observation)) < 1.5


def test_one_marker_is_not_enough_and_says_so():
    renderer = SyntheticCamera(CONFIG, [r.id for r in CONFIG.scenario.robots])
    observation = Perception(CONFIG).process(frame_without(renderer, {101, 102, 103}))
    assert not observation.calibrated and observation.calibration_source == "none"
    assert observation.robots == {} and observation.obstacles == []
    assert 1 in observation.markers_px  # the robot markers were still read


def test_the_last_calibration_is_held_while_the_markers_are_hidden():
    renderer = SyntheticCamera(CONFIG, [r.id for r in CONFIG.scenario.robots])
    perception = Perception(CONFIG)
    all_ids = set(CONFIG.markers.reference_ids)
    assert perception.process(frame_without(renderer, set(), t_s=0.0)).calibration_source == "markers"
    held = perception.process(frame_without(renderer, all_ids, t_s=5.0))
    assert held.calibrated and held.calibration_source == "held"
    assert max(position_errors_mm(held)) < 0.5
    expired = perception.process(
        frame_without(renderer, all_ids, t_s=5.0 + CONFIG.perception.calibration_hold_s)
    )
    assert not expired.calibrated and expired.robots == {}


def test_a_fixed_calibration_from_config_needs_no_reference_markers():
    renderer = SyntheticCamera(CONFIG, [r.id for r in CONFIG.scenario.robots])
    pixel_to_table = np.linalg.inv(renderer.model.homography)
    config = build_config(
        "four_robots", perception={"fixed_homography": (pixel_to_table / pixel_to_table[2, 2]).tolist()}
    )
    observation = Perception(config).process(frame_without(renderer, set(config.markers.reference_ids)))
    assert observation.calibrated and observation.calibration_source == "fixed"
    assert max(position_errors_mm(observation)) < 0.5


def test_lens_distortion_in_the_camera_config_is_taken_out():
    config = build_config("four_robots", camera={"k1": -0.08, "k2": 0.01})
    renderer = SyntheticCamera(config, [r.id for r in config.scenario.robots])
    observation = Perception(config).process(Frame(renderer.render(POSES), 0.0, 0))
    assert max(position_errors_mm(observation)) < 0.5


def test_a_c920_class_lens_with_its_calibration_is_as_good_as_a_perfect_camera():
    from twin.dataset import render_frames, score

    webcam = load_config("four_robots", profile="webcam")
    frames = render_frames(webcam, 3, np.random.default_rng(5), "webcam")

    def perceive(item):
        observation = Perception(item.config).process(Frame(item.image, 0.0, 0))
        robots = {r.id: (r.x_m, r.y_m, r.heading_rad) for r in observation.robots.values()}
        return robots, observation.obstacles, observation.calibrated

    figures = score(frames, perceive).summary()
    assert figures["missing"] == 0 and figures["position_p95_mm"] < 0.5 and figures["heading_p95_deg"] < 0.5
    assert figures["iou_median"] > 0.98 and figures["iou_worst"] > 0.95
