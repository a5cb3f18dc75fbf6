"""Perception scored against the twin's ground truth on 36 seeded frames.

Targets (issue 3): every robot in every frame; position error p95 <= 1 mm;
heading error p95 <= 1 degree; obstacle IoU >= 0.96 median and >= 0.85 in
the worst frame; nothing reported for markers, robot bodies or the floor.
"""

from __future__ import annotations

import pytest

from stack.messages import Frame
from stack.perception.pipeline import Perception
from twin.dataset import quality_set, score


def perceive(item):
    observation = Perception(item.config).process(Frame(item.image, 0.0, 0))
    robots = {i: (p.x_m, p.y_m, p.heading_rad) for i, p in observation.robots.items()}
    return robots, observation.obstacles, observation.calibrated


@pytest.fixture(scope="module")
def scores():
    return score(quality_set(), perceive)


def test_every_frame_is_calibrated_and_every_robot_found(scores):
    assert scores.uncalibrated == []
    assert scores.missing == []
    assert len(scores.position_mm) == (4 + 1 + 1 + 1) * 9


def test_positions_are_within_a_millimetre(scores):
    assert scores.summary()["position_p95_mm"] <= 1.0


def test_headings_are_within_a_degree(scores):
    assert scores.summary()["heading_p95_deg"] <= 1.0


def test_obstacle_outlines_match_the_true_polygons(scores):
    assert scores.summary()["iou_median"] >= 0.96
    assert scores.summary()["iou_worst"] >= 0.85


def test_no_obstacle_is_reported_for_markers_robots_or_floor(scores):
    assert scores.spurious == []


def test_every_obstacle_is_found_down_to_the_12_mm_pebble(scores):
    assert scores.missed_obstacles == []
