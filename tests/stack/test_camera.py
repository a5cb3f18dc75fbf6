"""The lens model: OpenCV's, exactly; its inverse to a millionth of a pixel; the config's defaults."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from stack.camera import Lens
from stack.config import load_config
from tests.conftest import build_config

WEBCAM = load_config("four_robots", profile="webcam").camera
BARREL = build_config(
    "four_robots",
    camera={"fx": 700.0, "fy": 705.0, "cx": 630.0, "cy": 366.0, "k1": -0.32, "k2": 0.12, "p1": 0.002},
).camera


def frame_points(camera, n: int = 20_000, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform((-0.5, -0.5), (camera.width_px - 0.5, camera.height_px - 0.5), (n, 2))


@pytest.mark.parametrize("camera", [WEBCAM, BARREL], ids=["c920", "strong barrel"])
def test_a_point_distorted_then_undistorted_comes_back_to_a_millionth_of_a_pixel(camera):
    lens = Lens(camera)
    undistorted = frame_points(camera)
    back = lens.undistort(lens.distort(undistorted))
    assert np.abs(back - undistorted).max() < 1e-6


@pytest.mark.parametrize("camera", [WEBCAM, BARREL], ids=["c920", "strong barrel"])
def test_the_distortion_is_opencvs_model(camera):
    lens = Lens(camera)
    undistorted = frame_points(camera, 500)
    rays = np.linalg.solve(lens.K, np.column_stack([undistorted, np.ones(len(undistorted))]).T).T
    expected, _ = cv2.projectPoints(rays, np.zeros(3), np.zeros(3), lens.K, lens.dist)
    assert lens.distort(undistorted) == pytest.approx(expected.reshape(-1, 2), abs=1e-9)


def test_unset_intrinsics_follow_the_table_scale_and_the_image_centre():
    camera = build_config(
        camera={"px_per_m": 800.0, "height_m": 1.25, "width_px": 1280, "height_px": 720}
    ).camera
    lens = Lens(camera)
    assert lens.K.tolist() == [[1000.0, 0.0, 639.5], [0.0, 1000.0, 359.5], [0.0, 0.0, 1.0]]
    assert not lens.distorted
    points = frame_points(camera, 10)
    assert np.array_equal(lens.undistort(points), points) and np.array_equal(lens.distort(points), points)
    assert camera.scale_px_per_m() == 800.0


def test_a_measured_focal_length_sets_the_scale_and_fy_defaults_to_fx():
    camera = build_config(camera={"fx": 930.0, "height_m": 1.16}).camera
    assert camera.focal_px() == (930.0, 930.0)
    assert camera.scale_px_per_m() == pytest.approx(930.0 / 1.16)


def test_the_undistortion_table_shows_each_delivered_pixel_its_undistorted_source():
    lens = Lens(WEBCAM)
    source = lens.undistortion_source(WEBCAM.width_px, WEBCAM.height_px)
    assert source is not None and source.shape == (720, 1280, 2)
    for col, row in [(0, 0), (1279, 719), (640, 360), (17, 700)]:
        assert lens.distort(source[row, col][None].astype(float))[0] == pytest.approx((col, row), abs=2e-4)
