"""The compiled edge kernels against analytic images: step positions, fitted corners,
cells read through them."""

from __future__ import annotations

import numpy as np

from stack.config import load_config
from stack.markers import robot_marker_corners
from stack.perception.edges import (
    ACROSS_PX,
    ALONG,
    crossing_offsets,
    read_bits,
    refine_corners,
    track_quads,
)
from stack.perception.tracking import _marker_bits
from twin.renderer import SyntheticCamera

CONFIG = load_config("four_robots")


def step_image(edge_x: float, dark: float = 40.0, light: float = 200.0) -> np.ndarray:
    """A vertical dark-to-light step at x = edge_x, area-sampled (pixel i spans i +- 0.5)."""
    columns = np.clip(np.arange(64) + 0.5 - edge_x, 0.0, 1.0)
    row = dark + (light - dark) * columns
    return np.round(np.tile(row, (32, 1))).astype(np.uint8)


def test_a_step_within_half_a_pixel_is_located_to_a_fiftieth_of_a_pixel():
    for edge_x in np.linspace(30.0, 31.0, 11):
        image = step_image(edge_x)
        points = np.array([[edge_x - 0.4, 10.0], [edge_x, 20.0], [edge_x + 0.45, 16.0]])
        normals = np.tile([1.0, 0.0], (3, 1))  # dark side first: the profile runs to +x
        offsets, crossed, contrast = crossing_offsets(image, points, normals)
        assert crossed.all() and contrast.all()
        np.testing.assert_allclose(points[:, 0] + offsets, edge_x, atol=0.02)


def test_a_flat_profile_has_no_contrast_and_no_crossing():
    image = np.full((32, 64), 120, np.uint8)
    _, crossed, contrast = crossing_offsets(image, np.array([[30.0, 10.0]]), np.array([[1.0, 0.0]]))
    assert not crossed[0] and not contrast[0]


def rendered_marker():
    ids = [r.id for r in CONFIG.scenario.robots]
    camera = SyntheticCamera(CONFIG, ids)
    poses = np.array([[*r.start_xy_m, 0.4] for r in CONFIG.scenario.robots])
    true_px = camera.model.project(robot_marker_corners(*poses[0], CONFIG.markers.robot_marker_m))
    return camera.render(poses), true_px, ids[0]


def test_corners_are_fitted_to_the_same_place_from_a_pixel_off():
    """The profiles reach 2.5 px either side of the edge: a start about a pixel off
    keeps them on the marker's dark border and its paper's light margin."""
    image, true_px, _ = rendered_marker()
    rng = np.random.default_rng(4)
    shifts = rng.uniform(-1.0, 1.0, (8, 1, 2)) + rng.uniform(-0.25, 0.25, (8, 4, 2))
    refined = refine_corners(image, true_px + shifts)
    assert np.abs(refined - true_px).max() < 0.1
    assert np.abs(refined - refined[0]).max() < 0.02  # wherever the search began


def test_corners_off_the_image_are_kept_as_given():
    image, true_px, _ = rendered_marker()
    outside = true_px - true_px.min(axis=0) - 1.0  # pushed over the image's top-left border
    np.testing.assert_array_equal(refine_corners(image, outside[None]), outside[None])


def test_cells_read_through_the_corners_give_the_markers_bits():
    image, true_px, marker_id = rendered_marker()
    bits, readable = read_bits(image, true_px[None].copy())  # dark border, light surround
    assert readable[0]
    np.testing.assert_array_equal(bits[0], _marker_bits(CONFIG.markers.dictionary, marker_id))


def test_a_marker_is_followed_only_as_itself():
    image, true_px, marker_id = rendered_marker()
    predicted = (true_px + 1.2)[None].copy()
    own = _marker_bits(CONFIG.markers.dictionary, marker_id)[None].copy()
    corners, kept = track_quads(image, predicted, own, ALONG, ACROSS_PX)
    assert kept[0] and np.abs(corners[0] - true_px).max() < 0.1
    other = _marker_bits(CONFIG.markers.dictionary, marker_id + 1)[None].copy()
    _, kept = track_quads(image, predicted, other, ALONG, ACROSS_PX)
    assert not kept[0]
    turned = np.roll(predicted, 1, axis=1)  # the same marker, a quarter turn off
    _, kept = track_quads(image, turned, own, ALONG, ACROSS_PX)
    assert not kept[0]
