"""The fast edge check gives exactly the dense check's verdict, and nothing slips through."""

from __future__ import annotations

import numpy as np
import pytest

from stack.occupancy import build_map
from stack.planning.collision import (
    jump_grid,
    probe_blocked,
    route_is_valid,
    segment_free,
    segment_free_dense,
)
from tests.stack.planning.conftest import scenario_map


@pytest.mark.parametrize("name", ["maze", "geometric", "concave_rooms", "four_robots"])
def test_fast_and_dense_checks_agree_on_random_segments(name):
    _, occupancy = scenario_map(name)
    grid, res = jump_grid(occupancy), occupancy.resolution_m
    rng = np.random.default_rng(1)
    a = rng.uniform([0, 0], [1.2, 0.8], (5000, 2))
    b = a + rng.uniform(-0.4, 0.4, (5000, 2))
    fast = [segment_free(*p, *q, grid, res) for p, q in zip(a, b, strict=True)]
    dense = [segment_free_dense(*p, *q, grid, res) for p, q in zip(a, b, strict=True)]
    assert fast == dense
    assert 0.1 < np.mean(fast) < 0.9  # both verdicts are exercised


@pytest.mark.parametrize("name", ["maze", "concave_rooms"])
def test_the_probe_only_refuses_blocked_segments_and_catches_most(name):
    _, occupancy = scenario_map(name)
    grid, res = jump_grid(occupancy), occupancy.resolution_m
    rng = np.random.default_rng(2)
    a = rng.uniform([0, 0], [1.2, 0.8], (5000, 2))
    b = np.clip(a + rng.uniform(-0.4, 0.4, (5000, 2)), 0.0, [1.2, 0.8])
    lengths = np.linalg.norm(b - a, axis=1)
    spacing = 2 * occupancy.guard_m
    probed = np.array(
        [probe_blocked(*p, *q, n, grid, res, spacing) for p, q, n in zip(a, b, lengths, strict=True)]
    )
    dense = np.array([segment_free_dense(*p, *q, grid, res) for p, q in zip(a, b, strict=True)])
    assert not np.any(probed & dense)  # never a free segment called blocked
    assert probed[~dense].mean() > 0.8  # most blocked ones refused without a walk


def test_a_wall_one_cell_thick_stops_even_grazing_segments():
    res = 0.002
    occupied = np.zeros((400, 600), bool)
    occupied[:, 300] = True  # x in [0.600, 0.602)
    occupancy = build_map([], width_m=1.2, height_m=0.8, resolution_m=res, guard_m=0.0001, occupied=occupied)
    grid = jump_grid(occupancy)
    rng = np.random.default_rng(0)
    for _ in range(2000):
        y0, y1 = rng.uniform(0.05, 0.75, 2)
        x0 = rng.uniform(0.40, 0.599)
        x1 = rng.uniform(0.603, 0.80)
        assert not segment_free(x0, y0, x1, y1, grid, res)
    # running alongside it, one cell away, is fine
    assert segment_free(0.598, 0.05, 0.599, 0.75, grid, res)


def test_route_validity_is_checked_segment_by_segment(maze):
    _, occupancy = maze
    through_wall = np.array([[0.14, 0.14], [0.45, 0.14]])
    around = np.array([[0.14, 0.14], [0.20, 0.70], [0.40, 0.70]])
    assert not route_is_valid(occupancy, through_wall)
    assert route_is_valid(occupancy, around)
    assert not route_is_valid(occupancy, np.array([[0.30, 0.30]]))  # a single point inside a wall
