"""The step from the (v, w) wanted to the wheels, shared by the mission's tick and the
environments' step: shaping, the filter, saturation."""

from __future__ import annotations

import numpy as np
import pytest

from stack.kinematics import DiffDrive
from stack.runtime.actuation import Actuation
from stack.safety.registry import build_safety_filter
from tests.conftest import build_config

DRIVE = DiffDrive(wheel_radius_m=0.016, wheel_base_m=0.05, max_wheel_rpm=150.0)


def test_velocity_actions_are_clipped_and_scaled_to_the_robot_s_limits():
    actuation = Actuation(DRIVE)
    v, w = actuation.velocities(np.array([[0.5, -0.25], [3.0, -2.0]]))
    assert v.tolist() == pytest.approx([0.5 * DRIVE.max_speed_m_s, DRIVE.max_speed_m_s])
    assert w.tolist() == pytest.approx([-0.25 * DRIVE.max_turn_rad_s, -DRIVE.max_turn_rad_s])


def test_saturation_keeps_each_robot_s_curvature_and_floats_stay_floats():
    actuation = Actuation(DRIVE)
    # full speed ahead and a turn: the outer wheel would need more than 150 RPM
    left, right = actuation.wheels(np.array([DRIVE.max_speed_m_s]), np.array([2.0]))
    assert max(abs(left[0]), abs(right[0])) == pytest.approx(150.0)
    v, w = DRIVE.body_velocity(left, right)
    assert w[0] / v[0] == pytest.approx(2.0 / DRIVE.max_speed_m_s)
    one = actuation.of_action(1.0, 1.0)
    assert all(isinstance(x, float) for x in one)
    assert one == pytest.approx(tuple(x[0] for x in actuation.of_actions(np.array([[1.0, 1.0]]))))


def test_a_wheel_action_is_the_wheels_share_of_their_limit():
    actuation = Actuation(DRIVE, action="wheels")
    assert actuation.of_action(0.5, -2.0) == (75.0, -150.0)
    left, right = actuation.of_actions(np.array([[0.5, -2.0]]))
    assert (left.tolist(), right.tolist()) == ([75.0], [-150.0])


def test_an_unknown_action_kind_is_refused_by_name():
    with pytest.raises(ValueError, match=r"action must be one of \('velocity', 'wheels'\), got 'torque'"):
        Actuation(DRIVE, action="torque")


def test_the_filter_holds_what_it_must_and_the_wheels_follow_what_it_lets_through():
    config = build_config("four_robots")
    actuation, fresh = (Actuation(DRIVE, build_safety_filter(config, [1, 2], "circle_rules")) for _ in "ab")
    # robot 1 drives straight at robot 2, a body's length ahead; robot 2 stands
    poses = np.array([[0.50, 0.40, 0.0], [0.56, 0.40, np.pi]])
    v, w = np.array([0.05, 0.0]), np.zeros(2)
    step = actuation(poses, v, w, np.array([True, False]), 0.0)
    assert 1 in step.holds and step.v_m_s[0] == 0.0
    assert (step.left_rpm[0], step.right_rpm[0]) == (0.0, 0.0)
    free = fresh(np.array([[0.2, 0.2, 0.0], [0.9, 0.6, 0.0]]), v, w, np.array([True, False]), 0.0)
    assert not free.holds
    assert free.left_rpm.tolist() == pytest.approx(list(DRIVE.wheel_rpm(0.05, 0.0)[0] * np.array([1.0, 0.0])))
