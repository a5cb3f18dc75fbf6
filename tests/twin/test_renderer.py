"""The synthetic camera: real ArUco detection finds what was drawn, where it was drawn."""

from __future__ import annotations

import copy

import cv2
import numpy as np
import pytest

from stack.config import load_config
from stack.geometry import wrap_angle
from stack.markers import reference_marker_corners
from twin.renderer import SyntheticCamera
from twin.settings import twin_settings, with_twin

FOUR = load_config("four_robots")


def detect(image, refine=cv2.aruco.CORNER_REFINE_SUBPIX):
    parameters = cv2.aruco.DetectorParameters()
    parameters.cornerRefinementMethod = refine
    detector = cv2.aruco.ArucoDetector(
        cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_ARUCO_ORIGINAL), parameters
    )
    corners, ids, _ = detector.detectMarkers(image)
    return {int(i): c.reshape(4, 2) for c, i in zip(corners, ids.ravel(), strict=True)}


def random_poses(config, rng):
    starts = np.array([[*r.start_xy_m, 0.0] for r in config.scenario.robots])
    starts[:, :2] += rng.uniform(-0.02, 0.02, (len(starts), 2))
    starts[:, 2] = rng.uniform(-np.pi, np.pi, len(starts))
    return starts


def with_camera(config, **camera):
    return config.model_copy(update={"camera": config.camera.model_copy(update=camera)})


@pytest.mark.parametrize(
    "camera",
    [
        {},
        {"roll_deg": 3.0, "tilt_x_deg": 1.5, "tilt_y_deg": -1.0},
        {"k1": -0.08, "k2": 0.01},
        {
            "fx": 930.0,
            "fy": 931.5,
            "cx": 645.3,
            "cy": 357.8,
            "k1": 0.1,
            "k2": -0.2,
            "p1": 0.001,
            "k3": 0.1,
            "height_m": 1.16,
        },
    ],
    ids=["straight", "tilted", "distorted", "full lens"],
)
def test_markers_are_found_where_the_robots_are(camera):
    config = with_camera(FOUR, **camera)
    rng = np.random.default_rng(7)
    ids = [r.id for r in config.scenario.robots]
    renderer = SyntheticCamera(config, ids)
    errors_mm, heading_deg = [], []
    for _ in range(5):
        poses = random_poses(config, rng)
        image = renderer.render(poses)
        found = detect(image)
        assert set(found) == {*ids, *config.markers.reference_ids}
        # Contour refinement puts corners ~1 px inside the marker but gives the
        # steadier edge directions: headings from it, positions from sub-pixel corners.
        along_edges = detect(image, cv2.aruco.CORNER_REFINE_CONTOUR)
        for k, rid in enumerate(ids):
            corners_m = renderer.model.pixel_to_world(found[rid])
            errors_mm.append(np.linalg.norm(corners_m.mean(axis=0) - poses[k, :2]) * 1e3)
            corners_m = renderer.model.pixel_to_world(along_edges[rid])
            front = (corners_m[0] + corners_m[1]) / 2 - corners_m.mean(axis=0)
            heading = np.arctan2(front[1], front[0])
            heading_deg.append(abs(np.degrees(wrap_angle(heading - poses[k, 2]))))
    assert max(errors_mm) < 1.0
    # Four detected corners fix the heading to about a degree (0.3 px over a
    # 34 px marker); a wrong orientation contract would be off by 90 or 180.
    assert max(heading_deg) < 2.0
    assert np.mean(heading_deg) < 0.6


def test_reference_markers_sit_at_the_configured_corners():
    renderer = SyntheticCamera(FOUR, [])
    found = detect(renderer.render(np.zeros((0, 3))))
    for marker_id, corners_m in reference_marker_corners(FOUR).items():
        seen_m = renderer.model.pixel_to_world(found[marker_id])
        assert np.abs(seen_m - corners_m).max() < 1e-3  # corner by corner, ArUco order


def test_obstacles_and_table_are_drawn_at_their_grey_levels():
    renderer = SyntheticCamera(FOUR, [])
    image = renderer.render(np.zeros((0, 3)))
    points_m = np.array([[0.60, 0.40], [0.25, 0.45], [-0.05, 0.40]])
    obstacle, table, floor = renderer.model.project(points_m).round().astype(int)
    assert image[obstacle[1], obstacle[0]] == twin_settings(FOUR).look.obstacle  # the round obstacle's centre
    assert image[table[1], table[0]] == twin_settings(FOUR).look.table
    assert image[floor[1], floor[0]] == twin_settings(FOUR).look.floor


def test_same_seed_same_frame_bytes():
    config = with_twin(FOUR, effects={"noise_std": 4.0, "blur_sigma_px": 0.8})
    poses = random_poses(config, np.random.default_rng(1))
    ids = [r.id for r in config.scenario.robots]
    a = SyntheticCamera(config, ids, np.random.default_rng(3)).render(poses).copy()
    b = SyntheticCamera(config, ids, np.random.default_rng(3)).render(poses).copy()
    c = SyntheticCamera(config, ids, np.random.default_rng(4)).render(poses).copy()
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


def test_sensor_noise_has_the_configured_spread():
    config = with_twin(FOUR, effects={"noise_std": 5.0})
    renderer = SyntheticCamera(config, [], np.random.default_rng(0))
    image = renderer.render(np.zeros((0, 3))).astype(float)
    (c0, r1), (c1, r0) = renderer.model.project(np.array([[0.10, 0.30], [0.25, 0.50]])).astype(int)
    table_patch = image[r0:r1, c0:c1] - twin_settings(config).look.table  # a plain stretch of table
    assert table_patch.std() == pytest.approx(5.0, rel=0.1)
    assert abs(table_patch.mean()) < 0.3


def test_jpeg_compression_is_what_a_cameras_mjpeg_stream_delivers():
    config = with_twin(FOUR, effects={"jpeg_quality": 80})
    poses = random_poses(FOUR, np.random.default_rng(2))
    plain = SyntheticCamera(FOUR, [r.id for r in FOUR.scenario.robots]).render(poses)
    compressed = SyntheticCamera(config, [r.id for r in FOUR.scenario.robots]).render(poses)
    _, encoded = cv2.imencode(".jpg", plain, [cv2.IMWRITE_JPEG_QUALITY, 80])
    assert np.array_equal(compressed, cv2.imdecode(encoded, cv2.IMREAD_UNCHANGED))
    difference = np.abs(compressed.astype(int) - plain)
    assert 0 < difference.mean() < 2 and difference.max() > 5  # ringing at the edges


def test_lighting_falloff_darkens_the_corners():
    config = with_twin(FOUR, effects={"lighting_falloff": 0.3})
    renderer = SyntheticCamera(config, [])
    image = renderer.render(np.zeros((0, 3)))
    (cc, rc), (ck, rk) = renderer.model.project(np.array([[0.6, 0.55], [0.07, 0.07]])).round().astype(int)
    centre, corner = int(image[rc, cc]), int(image[rk, ck])  # both plain table
    assert centre > 0.97 * twin_settings(config).look.table
    assert corner < 0.9 * centre  # 1 - 0.3 * 0.575 at this spot of the frame


def test_motion_blur_smears_a_moving_robot_along_its_motion():
    config = with_twin(FOUR, effects={"motion_blur": True, "exposure_s": 0.03})
    renderer = SyntheticCamera(config, [1])
    pose = np.array([[0.6, 0.2, 0.0]])
    still = renderer.render(pose, np.zeros((1, 3))).copy()
    moving = renderer.render(pose, np.array([[0.25, 0.0, 0.0]])).copy()
    row = int(renderer.model.project(pose[:, :2])[0, 1])

    # Along x the edge of the body spreads over more columns; across it stays sharp.
    def edge_width(line):
        return int(np.count_nonzero((line > 60) & (line < 190)))

    assert edge_width(moving[row, :]) > edge_width(still[row, :]) + 6


OPTICS = {
    "falloff": ({"lighting_falloff": 0.2}, {}),
    "defocus and a webcam's lens": (
        {"lighting_falloff": 0.2, "blur_sigma_px": 0.8},
        {"fx": 930.0, "fy": 931.5, "cx": 645.3, "cy": 357.8, "k1": 0.1, "k2": -0.2, "p1": 0.001, "k3": 0.1},
    ),
    "a strong barrel lens": ({"blur_sigma_px": 1.5}, {"k1": -0.3, "k2": 0.1, "p2": 0.002}),
}


@pytest.mark.parametrize("optics", OPTICS.values(), ids=OPTICS.keys())
def test_a_kept_canvas_renders_what_drawing_afresh_does(optics):
    """Robots that stay, move, crowd each other (windows and bodies overlapping) and are
    hidden and shown again: every frame equals a fresh camera's first, byte for byte (the
    defocus and the lens applied again only around the robots, as over the whole frame)."""
    effects, camera = optics
    config = with_twin(FOUR, effects=effects)
    config = config.model_copy(update={"camera": FOUR.camera.model_copy(update=camera)})
    ids = [r.id for r in config.scenario.robots]
    fresh = SyntheticCamera(config, ids)
    kept = copy.deepcopy(fresh)
    rng = np.random.default_rng(3)
    poses = np.array([[0.50, 0.40, 0.0], [0.545, 0.40, 0.7], [0.50, 0.445, -0.4], [0.9, 0.6, 2.0]])
    for k in range(40):
        moving = rng.random(len(ids)) < 0.5
        poses[moving] += rng.normal(0.0, [0.004, 0.004, 0.1], (int(moving.sum()), 3))
        hide = {ids[1]} if 10 <= k < 20 else set()
        if k >= 30:
            kept.hidden = {ids[2]}
        expected = copy.deepcopy(fresh)
        expected.hidden = set(kept.hidden)
        frame = kept.render(poses, hide=hide)
        assert np.array_equal(frame, expected.render(poses, hide=hide)), f"frame {k}"
        frame[:] = 0  # a frame is the caller's own: the canvas does not change with it
    assert np.array_equal(kept.render(poses), expected.render(poses))
    _, whole = kept._optics_of(kept._canvas)  # defocus and lens over the whole frame at once
    assert np.array_equal(kept.render(poses), whole)


@pytest.mark.parametrize("optics", OPTICS.values(), ids=OPTICS.keys())
def test_smeared_frames_between_still_ones_are_what_drawing_afresh_gives(optics):
    effects, camera = optics
    config = with_twin(FOUR, effects={**effects, "motion_blur": True})
    config = config.model_copy(update={"camera": FOUR.camera.model_copy(update=camera)})
    ids = [r.id for r in config.scenario.robots]
    fresh = SyntheticCamera(config, ids)
    kept = copy.deepcopy(fresh)
    rng = np.random.default_rng(4)
    poses = random_poses(config, rng)
    for k in range(20):
        poses[:, :2] += rng.normal(0.0, 0.01, (len(ids), 2))
        velocities = (
            None if k % 5 == 4 else np.column_stack([rng.normal(0, 0.2, (len(ids), 2)), np.zeros(len(ids))])
        )
        frame = kept.render(poses, velocities)
        assert np.array_equal(frame, copy.deepcopy(fresh).render(poses, velocities)), f"frame {k}"
