"""Differential-drive kinematics against the closed-form wheel model."""

from __future__ import annotations

import numpy as np
import pytest

from stack.config import load_config
from stack.kinematics import RPM_TO_RAD_S, DiffDrive

DRIVE = DiffDrive(wheel_radius_m=0.016, wheel_base_m=0.05, max_wheel_rpm=150.0)


def test_from_config_copies_the_robot_geometry():
    robot = load_config("four_robots").robot
    drive = DiffDrive.from_config(robot)
    assert (drive.wheel_radius_m, drive.wheel_base_m, drive.max_wheel_rpm) == (
        robot.wheel_radius_m,
        robot.wheel_base_m,
        robot.max_wheel_rpm,
    )


def test_limits_match_the_wheel_model():
    assert DRIVE.max_speed_m_s == pytest.approx(150.0 * RPM_TO_RAD_S * 0.016)
    v, w = DRIVE.body_velocity(-150.0, 150.0)
    assert v == pytest.approx(0.0)
    assert DRIVE.max_turn_rad_s == pytest.approx(w)


def test_wheel_rpm_inverts_body_velocity():
    rng = np.random.default_rng(3)
    v, w = rng.uniform(-0.2, 0.2, 50), rng.uniform(-8.0, 8.0, 50)
    back_v, back_w = DRIVE.body_velocity(*DRIVE.wheel_rpm(v, w))
    np.testing.assert_allclose(back_v, v, atol=1e-12)
    np.testing.assert_allclose(back_w, w, atol=1e-12)


def test_saturate_keeps_curvature():
    left, right = DRIVE.saturate(np.array([300.0]), np.array([150.0]))
    assert max(abs(left[0]), abs(right[0])) == pytest.approx(150.0)
    assert left[0] / right[0] == pytest.approx(2.0)


def test_non_positive_geometry_is_named():
    with pytest.raises(ValueError, match="wheel_base_m"):
        DiffDrive(wheel_radius_m=0.016, wheel_base_m=0.0, max_wheel_rpm=150.0)


def test_one_robot_in_plain_floats_is_the_fleet_s_arithmetic():
    drive = DiffDrive.from_config(load_config("four_robots").robot)
    for v, w in [(0.05, 0.3), (0.5, -4.0), (-0.2, 0.0), (0.0, 9.0)]:
        left, right = drive.saturate(*drive.wheel_rpm(v, w))
        assert isinstance(left, float) and isinstance(right, float)
        fleet = drive.saturate(*drive.wheel_rpm(np.array([v]), np.array([w])))
        assert (left, right) == (float(fleet[0][0]), float(fleet[1][0]))
        assert drive.body_velocity(left, right) == pytest.approx(
            tuple(float(x[0]) for x in drive.body_velocity(np.array([left]), np.array([right])))
        )
