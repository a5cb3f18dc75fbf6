"""Lens calibration: views of a board rendered through the twin's lens give that lens back,
as closely as OpenCV's plain calibration of the same views; unusable views are set aside with
the reason, and too few are one line."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from stack.camera import Lens
from stack.config import load_config
from stack.perception.charuco import BoardSpec
from stack.perception.lens_calibration import (
    BoardFinder,
    BoardView,
    CalibrationError,
    Coverage,
    Rejection,
    calibrate,
)
from twin.board_views import BoardViewRenderer, board_poses

CAMERA = load_config("four_robots", profile="webcam").camera
SPEC = BoardSpec()
SIZE = (CAMERA.width_px, CAMERA.height_px)


@pytest.fixture(scope="module")
def renderer() -> BoardViewRenderer:
    return BoardViewRenderer(CAMERA, SPEC)


@pytest.fixture(scope="module")
def views(renderer) -> list[BoardView]:
    finder = BoardFinder(SPEC)
    found = [
        finder.find(renderer.render(p), f"view {k}")
        for k, p in enumerate(board_poses(CAMERA, SPEC, 20, np.random.default_rng(0)))
    ]
    assert all(isinstance(v, BoardView) for v in found), [v for v in found if isinstance(v, Rejection)]
    return found  # type: ignore[return-value]


def test_views_rendered_through_the_twins_lens_give_the_lens_back(views):
    result = calibrate(views, SIZE)
    fx, fy = CAMERA.focal_px()
    cx, cy = CAMERA.principal_point_px()
    assert result.K[0, 0] == pytest.approx(fx, rel=0.003) and result.K[1, 1] == pytest.approx(fy, rel=0.003)
    assert abs(result.K[0, 2] - cx) < 2.0 and abs(result.K[1, 2] - cy) < 2.0
    assert result.rms_px < 0.3 and result.views_used == 20 and result.rejected == []
    # What perception needs: the fitted lens straightens the frame as the true one does, up to
    # the homography the table's calibration absorbs, to a tenth of a pixel.
    grid = np.stack(np.meshgrid(np.linspace(0, 1279, 33), np.linspace(0, 719, 19)), -1).reshape(-1, 2)
    true_points = Lens(CAMERA).undistort(grid)
    fitted = cv2.undistortPoints(grid.reshape(-1, 1, 2), result.K, result.dist, P=result.K).reshape(-1, 2)
    H, _ = cv2.findHomography(fitted, true_points, 0)
    straightened = cv2.perspectiveTransform(fitted.reshape(-1, 1, 2), H).reshape(-1, 2)
    error = np.linalg.norm(straightened - true_points, axis=1)
    assert np.percentile(error, 95) < 0.1 and error.max() < 0.5  # the worst: the frame's very corner
    assert result.coverage.fraction == 1.0 and result.warnings() == []


def test_it_is_as_close_as_opencvs_plain_calibration_of_the_same_views(views):
    ours = calibrate(views, SIZE)
    _, K, _, _, _ = cv2.calibrateCamera(
        [v.object_points for v in views], [v.image_points for v in views], SIZE, None, None
    )
    fx, _ = CAMERA.focal_px()
    cx, cy = CAMERA.principal_point_px()
    assert abs(ours.K[0, 0] - fx) <= abs(K[0, 0] - fx) + 1e-6
    assert np.hypot(*(ours.K[:2, 2] - (cx, cy))) <= np.hypot(*(K[:2, 2] - (cx, cy))) + 1e-6


def test_a_view_that_does_not_fit_the_others_is_left_out_with_the_reason(views):
    bent = views[3]
    rng = np.random.default_rng(1)
    moved = BoardView(
        bent.name,
        bent.image_points + rng.normal(0, 4.0, bent.image_points.shape).astype(np.float32),
        bent.object_points,
    )
    result = calibrate([*views[:3], moved, *views[4:]], SIZE)
    assert [r.name for r in result.rejected] == ["view 3"]
    assert "over 3 times the median" in result.rejected[0].reason
    assert result.views_used == 19 and result.rms_px < 0.3


def test_too_few_views_is_one_line(views):
    with pytest.raises(
        CalibrationError, match=r"^4 usable views of the board: a calibration needs at least 5"
    ):
        calibrate(views[:4], SIZE)


def test_views_of_the_centre_only_warn_that_the_corners_are_extrapolated(views):
    centre = [v for v in views if Coverage.of([v], SIZE).covered <= {(1, 1), (2, 1)}]
    assert Coverage.of(centre, SIZE).uncovered_corners == [
        "top-left",
        "top-right",
        "bottom-left",
        "bottom-right",
    ]
    warnings = calibrate(views[:8], SIZE).warnings()
    assert any("only 8 views" in w for w in warnings)


def test_unusable_views_say_why(renderer):
    finder = BoardFinder(SPEC)
    blank = np.full((720, 1280), 70, np.uint8)
    assert finder.find(blank, "blank") == Rejection("blank", "no board found")
    pose = board_poses(CAMERA, SPEC, 1, np.random.default_rng(2))[0]
    other = BoardViewRenderer(CAMERA, BoardSpec(dictionary="DICT_4X4_50")).render(pose)
    reason = finder.find(other, "other").reason  # type: ignore[union-attr]
    assert (
        reason.startswith("no board of DICT_5X5_100, but")
        and "markers of DICT_4X4_50: check --dictionary" in reason
    )
    wrong_size = BoardFinder(BoardSpec(squares_x=9, squares_y=6)).find(renderer.render(pose), "v")
    assert isinstance(wrong_size, Rejection)
    assert "but no corners of a 9 x 6 board between them: check --squares" in wrong_size.reason
    half = renderer.render(pose).copy()
    found = finder.find(half, "whole")
    assert isinstance(found, BoardView)
    xs = found.image_points[:, 0]
    half[:, : int(np.sort(xs)[-3]) - 5] = 70  # all but the last column of corners hidden
    cut = finder.find(half, "cut")
    assert isinstance(cut, Rejection) and "show more of" in cut.reason
