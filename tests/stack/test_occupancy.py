"""The occupancy map: a true disc guard band, a distance field that never overstates clearance."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stack.config import load_config
from stack.geometry import obstacle_outline
from stack.occupancy import build_map, guard_band_m, map_from_config

RES = 0.002
GUARD = 0.045


def cell_centres(grid_map):
    rows, cols = grid_map.shape
    x = (np.arange(cols) + 0.5) * grid_map.resolution_m
    y = (np.arange(rows) + 0.5) * grid_map.resolution_m
    return np.meshgrid(x, y)


def test_guard_band_is_the_disc_dilation_of_a_round_obstacle():
    centre, radius = np.array([0.6, 0.4]), 0.07
    circle = obstacle_outline(load_config("four_robots").scenario.obstacles[0])  # the 7 cm disc at (0.6, 0.4)
    grid_map = build_map([circle], width_m=1.2, height_m=0.8, resolution_m=RES, guard_m=GUARD)
    x, y = cell_centres(grid_map)
    distance = np.hypot(x - centre[0], y - centre[1]) - radius  # analytic distance to the disc
    near_border = (
        (x < GUARD + 2 * RES)
        | (y < GUARD + 2 * RES)
        | (x > 1.2 - GUARD - 2 * RES)
        | (y > 0.8 - GUARD - 2 * RES)
    )
    free = grid_map.free
    # everything closer than the guard band is blocked (the map is conservative) ...
    assert not free[distance < GUARD].any()
    # ... and it blocks no more than one and a half cells beyond the analytic disc
    assert free[(distance > GUARD + 1.5 * RES) & ~near_border].all()
    # round, not square: in every direction the band ends at the same radius
    radius_of = np.hypot(x - centre[0], y - centre[1])
    angle_of = np.arctan2(y - centre[1], x - centre[0])
    blocked_here = ~free & ~near_border & (radius_of < 0.2)
    reach = [radius_of[blocked_here & (np.abs(angle_of - a) < 0.05)].max() for a in np.linspace(-3, 3, 25)]
    assert max(reach) - min(reach) < 2 * RES
    assert min(reach) >= radius + GUARD - RES


def test_clearance_is_a_tight_lower_bound_of_the_true_distance():
    outlines = [obstacle_outline(o) for o in load_config("geometric").scenario.obstacles]
    grid_map = build_map(outlines, width_m=1.2, height_m=0.8, resolution_m=RES, guard_m=GUARD)
    rng = np.random.default_rng(0)
    points = rng.uniform([0, 0], [1.2, 0.8], (2000, 2))

    from stack.geometry import signed_distance_to_polygon

    true = np.array(
        [
            min(
                min(p[0], p[1], 1.2 - p[0], 0.8 - p[1]),
                *(signed_distance_to_polygon(p, outline) for outline in outlines),
            )
            for p in points
        ]
    )
    measured = grid_map.clearance_at(points)
    assert np.all(measured <= np.maximum(true, 0) + 1e-9)
    outside = true > 0.01
    assert np.all(measured[outside] >= true[outside] - 2.5 * RES)


def test_the_table_border_is_guarded():
    grid_map = build_map([], width_m=1.2, height_m=0.8, resolution_m=RES, guard_m=GUARD)
    assert not grid_map.is_free(
        np.array([[GUARD - 0.002, 0.4], [0.6, 0.8 - GUARD + 0.002], [-0.01, 0.4]])
    ).any()
    assert grid_map.is_free(np.array([[GUARD + 0.004, 0.4], [0.6, 0.4]])).all()


def test_a_concave_room_keeps_its_pocket_open():
    config = load_config("concave_rooms")
    grid_map = map_from_config(config, [obstacle_outline(o) for o in config.scenario.obstacles])
    inside_c_room = np.array([[0.28, 0.40]])  # the robot's start, deep inside the C
    assert grid_map.is_free(inside_c_room).all()
    assert not grid_map.is_free(np.array([[0.115, 0.40]])).any()  # on the C's back wall


def test_robots_can_be_added_as_discs():
    grid_map = build_map(
        [], width_m=1.2, height_m=0.8, resolution_m=RES, guard_m=GUARD, discs_m=[(0.5, 0.4, 0.0424)]
    )
    assert grid_map.occupied[grid_map.cell_of(np.array([[0.5, 0.4]]))].all()
    assert grid_map.clearance_at(np.array([[0.6, 0.4]]))[0] == pytest.approx(0.1 - 0.0424, abs=2.5 * RES)


def test_the_guard_band_is_the_robot_radius_plus_the_margin():
    config = load_config("four_robots")
    assert guard_band_m(config) == pytest.approx(0.06 * math.sqrt(0.5) + config.perception.guard_margin_m)
    assert guard_band_m(config, margin_m=0.01) == pytest.approx(0.06 * math.sqrt(0.5) + 0.01)


def test_a_grid_of_the_wrong_shape_is_refused():
    with pytest.raises(ValueError, match=r"occupied grid is \(10, 10\), expected \(400, 600\)"):
        build_map(
            [], width_m=1.2, height_m=0.8, resolution_m=RES, guard_m=GUARD, occupied=np.zeros((10, 10), bool)
        )


def test_discs_added_to_a_built_map_match_a_map_built_with_them():
    config = load_config("four_robots")
    polygons = [obstacle_outline(o) for o in config.scenario.obstacles]
    discs = [(0.30, 0.60, 0.04), (0.95, 0.20, 0.03)]
    rebuilt = map_from_config(config, polygons, discs_m=discs)
    added = map_from_config(config, polygons).with_discs(discs)
    x, y = cell_centres(added)
    truth = np.min([np.hypot(x - cx, y - cy) - r for cx, cy, r in discs], axis=0)
    # exact near the discs: the field is the true distance where a disc is nearest
    near = (truth > 0) & (truth < np.asarray(rebuilt.clearance_m))
    assert np.allclose(added.clearance_m[near], truth[near], atol=1e-6)
    # and never more than a cell away from the rebuilt map's verdicts or field
    assert np.abs(added.clearance_m - rebuilt.clearance_m).max() < 1.5 * RES
    assert (added.free != rebuilt.free).mean() < 0.002
    assert added.with_discs([]) is added
