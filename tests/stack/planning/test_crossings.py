"""The route-crossing check on constructed routes."""

from __future__ import annotations

import numpy as np
import pytest

from stack.planning.crossings import route_crossings


def test_crossing_routes_are_reported_where_they_cross():
    routes = {1: np.array([[0.1, 0.1], [0.5, 0.5]]), 2: np.array([[0.1, 0.5], [0.3, 0.4], [0.5, 0.1]])}
    [crossing] = route_crossings(routes, 0.085)
    assert (crossing.robot_a, crossing.robot_b, crossing.kind) == (1, 2, "cross")
    x, y = crossing.point_m
    assert x == pytest.approx(y)  # on robot 1's diagonal
    assert crossing.distance_m == 0.0


def test_routes_passing_close_are_reported_with_their_distance():
    routes = {3: np.array([[0.1, 0.1], [0.9, 0.1]]), 4: np.array([[0.1, 0.16], [0.5, 0.15], [0.9, 0.2]])}
    [close] = route_crossings(routes, 0.085)
    assert close.kind == "close"
    assert close.distance_m == pytest.approx(0.05)
    assert close.point_m == pytest.approx((0.5, 0.125))


def test_routes_far_apart_and_single_points_are_not_reported():
    routes = {
        1: np.array([[0.1, 0.1], [0.9, 0.1]]),
        2: np.array([[0.1, 0.5], [0.9, 0.5]]),
        3: np.array([[0.5, 0.3]]),
    }
    assert route_crossings(routes, 0.085) == []
