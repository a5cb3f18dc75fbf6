"""Controllers against closed-form cases, and wheel saturation that keeps the curvature."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stack.config import load_config
from stack.control.heading_pid import HeadingPID, PIDSettings
from stack.control.inverse_kinematics import InverseKinematics
from stack.control.registry import build_controller
from stack.control.route import RouteProgress
from stack.geometry import subdivide
from stack.kinematics import DiffDrive
from stack.registry import UnknownEntry

CONFIG = load_config()
CONTROL = CONFIG.control
IK = InverseKinematics(gain=3.0, offset_m=0.03)
DRIVE = DiffDrive(wheel_radius_m=0.016, wheel_base_m=0.05, max_wheel_rpm=150.0)


def test_reference_gain_is_converted_from_degrees():
    assert CONTROL.settings(PIDSettings, "pid").heading_kp == pytest.approx(0.13 * 180 / math.pi, rel=1e-4)


def pid() -> HeadingPID:
    return HeadingPID.from_config(CONFIG, 1)


def test_pid_drives_straight_at_its_speed_when_aimed():
    controller = pid()
    controller.turning[:] = False
    v, w, error = controller.step(np.array([[0.2, 0.2, 0.0]]), np.array([[0.5, 0.2]]), np.array([1 / 30]))
    assert v[0] == pytest.approx(0.008) and w[0] == pytest.approx(0.0) and error[0] == pytest.approx(0.0)


def test_pid_turns_in_place_towards_a_target_behind():
    controller = pid()
    v, w, error = controller.step(np.array([[0.2, 0.2, 0.0]]), np.array([[0.2, 0.5]]), np.array([1 / 30]))
    assert v[0] == 0.0 and controller.turning[0]
    assert error[0] == pytest.approx(math.pi / 2)
    assert w[0] == pytest.approx(controller.kp * math.pi / 2)  # P only by default


def test_pid_errors_wrap_across_plus_minus_pi():
    # heading 179 deg, target at -179 deg: the error is +2 deg, not -358
    pose = np.array([[0.5, 0.5, math.radians(179)]])
    target = pose[:, :2] + [math.cos(math.radians(-179)), math.sin(math.radians(-179))]
    _, w, error = pid().step(pose, target, np.array([1 / 30]))
    assert math.degrees(error[0]) == pytest.approx(2.0)
    assert w[0] > 0


def test_pid_integral_is_clamped_and_uses_the_measured_sample_time():
    controller = HeadingPID(
        kp=0.0, ki=1.0, kd=0.0, integral_limit=0.3, tolerance_rad=0.1, speed_m_s=0.01, n_robots=1
    )
    pose, target = np.array([[0.0, 0.0, 0.0]]), np.array([[0.0, 1.0]])  # error +pi/2
    _, w, _ = controller.step(pose, target, np.array([0.1]))
    assert w[0] == pytest.approx(math.pi / 2 * 0.1)  # ki * e * dt
    for _ in range(100):
        _, w, _ = controller.step(pose, target, np.array([0.1]))
    assert w[0] == pytest.approx(0.3)  # anti-windup
    controller.reset(np.array([0]))
    _, w, _ = controller.step(pose, target, np.array([0.1]))
    assert w[0] == pytest.approx(math.pi / 2 * 0.1)  # the reset forgot the integral


def test_ik_closed_form_ahead_and_to_the_side():
    pose = np.array([[0.2, 0.2, 0.0]])
    v, w, _ = IK.step(pose, np.array([[0.2 + 0.03 + 0.02, 0.2]]), np.array([0.03]))
    assert v[0] == pytest.approx(3.0 * 0.02) and w[0] == pytest.approx(0.0)
    v, w, _ = IK.step(pose, np.array([[0.23, 0.21]]), np.array([0.03]))
    assert v[0] == pytest.approx(0.0, abs=1e-12) and w[0] == pytest.approx(3.0 * 0.01 / 0.03)


def test_saturation_scales_both_wheels_and_keeps_the_curvature():
    v, w = np.array([0.3]), np.array([4.0])
    left, right = DRIVE.wheel_rpm(v, w)
    sl, sr = DRIVE.saturate(left, right)
    assert max(abs(sl[0]), abs(sr[0])) == pytest.approx(150.0)
    v2, w2 = DRIVE.body_velocity(sl, sr)
    assert w2[0] / v2[0] == pytest.approx(w[0] / v[0])
    # under the limit nothing changes
    assert DRIVE.saturate(np.array([10.0]), np.array([-20.0])) == (
        pytest.approx([10.0]),
        pytest.approx([-20.0]),
    )


def test_wheel_speeds_round_trip_through_the_unicycle_model():
    v, w = np.array([0.05, -0.02, 0.0]), np.array([0.0, 1.5, -3.0])
    left, right = DRIVE.wheel_rpm(v, w)
    v2, w2 = DRIVE.body_velocity(left, right)
    np.testing.assert_allclose(v2, v)
    np.testing.assert_allclose(w2, w)


def test_routes_are_cut_into_short_pieces_and_waypoints_are_taken_in_turn():
    route = subdivide(np.array([[0.0, 0.0], [0.1, 0.0], [0.1, 0.05]]), 0.02)
    assert len(route) == 1 + 5 + 3
    assert np.max(np.linalg.norm(np.diff(route, axis=0), axis=1)) <= 0.02 + 1e-12
    progress = RouteProgress(route, waypoint_radius_m=0.01, goal_tolerance_m=0.005)
    assert progress.advance(np.array([0.015, 0.0])) and np.allclose(progress.target, [0.04, 0.0])
    assert progress.cross_track_m(np.array([0.03, 0.004])) == pytest.approx(0.004)
    assert not progress.arrived(np.array([0.1, 0.04]))
    assert progress.arrived(np.array([0.1, 0.047]))


def test_unknown_controller_is_refused():
    with pytest.raises(UnknownEntry, match="unknown controller 'mpc': expected one of 'ik', 'pid'"):
        build_controller(CONFIG, 1, "mpc")


def test_the_ik_controller_follows_subsegments_and_the_pid_the_plain_route():
    route = np.array([[0.0, 0.0], [0.1, 0.0]])
    assert len(build_controller(CONFIG, 1, "ik").prepare_route(route)) == 1 + 5
    assert build_controller(CONFIG, 1, "pid").prepare_route(route) is route
