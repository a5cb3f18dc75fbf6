"""Physics of the twin against closed-form differential-drive motion."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stack.geometry import wrap_angle
from stack.kinematics import RPM_TO_RAD_S
from twin.physics import TwinWorld
from twin.settings import twin_settings

START = {"id": 1, "start_xy_m": [0.6, 0.4], "start_heading_deg": 30.0}


def unicycle_arc(x, y, phi, v, w, t):
    """Closed-form pose after driving (v, w) for t seconds."""
    if abs(w) < 1e-12:
        return x + v * t * math.cos(phi), y + v * t * math.sin(phi), phi
    r = v / w
    phi_t = phi + w * t
    return x + r * (math.sin(phi_t) - math.sin(phi)), y - r * (math.cos(phi_t) - math.cos(phi)), phi_t


@pytest.mark.parametrize("left_rpm, right_rpm", [(60, 60), (40, 90), (-50, 50), (100, 70)])
def test_constant_wheels_follow_the_analytic_arc(make_config, left_rpm, right_rpm):
    """After the wheels' traction has spun the body up (0.1 s), one second of
    constant wheel speeds ends on the closed-form unicycle arc."""
    config = make_config(robots=[START], robot={"motor_time_constant_s": 0.0, "firmware_watchdog_s": 5.0})
    world = TwinWorld(config)
    world.command_wheels(1, left_rpm, right_rpm)
    world.step(round(0.1 / world.step_s))
    x0, y0, phi0 = world.poses()[0]
    t0 = world.time_s
    world.step(round(1.0 / world.step_s))

    r, L = config.robot.wheel_radius_m, config.robot.wheel_base_m
    v = r / 2 * (right_rpm + left_rpm) * RPM_TO_RAD_S
    w = r / L * (right_rpm - left_rpm) * RPM_TO_RAD_S
    x, y, phi = unicycle_arc(x0, y0, phi0, v, w, world.time_s - t0)
    pose = world.poses()[0]
    assert math.hypot(pose[0] - x, pose[1] - y) < 1e-3
    assert abs(math.degrees(wrap_angle(pose[2] - phi))) < 0.5


def test_setpoints_saturate_at_the_motor_limit(make_config):
    config = make_config(robots=[START], robot={"motor_time_constant_s": 0.0})
    world = TwinWorld(config)
    world.command_wheels(1, 400.0, -400.0)
    world.step(10)
    np.testing.assert_allclose(world.wheel_rpm[0], [150.0, -150.0])


def test_commanding_the_fleet_at_once_sets_what_one_command_at_a_time_does(make_config):
    robots = [{"id": k + 1, "start_xy_m": [0.2 + 0.2 * k, 0.4]} for k in range(4)]
    config = make_config(
        robots=robots,
        robot={"motor_dead_band_rpm": 5.0},
        backend={"twin": {"robot": {"motor_gain_spread": 0.1}}},
    )
    left, right = np.array([400.0, 3.0, -60.0, 20.0]), np.array([-400.0, 80.0, -2.0, 150.0])
    one_by_one, at_once = (
        TwinWorld(config, rng=np.random.default_rng(1)),
        TwinWorld(config, rng=np.random.default_rng(1)),
    )
    for k in range(4):
        one_by_one.command_wheels(k + 1, left[k], right[k])
    at_once.command_fleet(left, right)
    np.testing.assert_array_equal(at_once.wheel_target_rpm, one_by_one.wheel_target_rpm)
    assert at_once.wheel_target_rpm[1, 0] == 0.0 and at_once.wheel_target_rpm[2, 1] == 0.0  # dead band
    assert np.abs(at_once.wheel_target_rpm).max() <= 150.0 * 1.1


def test_wheel_speed_step_response_is_first_order(make_config):
    tau = 0.05
    config = make_config(robots=[START], robot={"motor_time_constant_s": tau})
    world = TwinWorld(config)
    world.command_wheels(1, 100.0, 100.0)
    samples = []
    for _ in range(60):
        world.step(1)
        samples.append((world.time_s, world.wheel_rpm[0, 0]))
    t, rpm = np.array(samples).T
    np.testing.assert_allclose(rpm, 100.0 * (1 - np.exp(-t / tau)), atol=1e-9)


def test_firmware_watchdog_stops_a_robot_without_commands(make_config):
    config = make_config(robots=[START], robot={"motor_time_constant_s": 0.0, "firmware_watchdog_s": 0.25})
    world = TwinWorld(config)
    world.command_wheels(1, 80.0, 80.0)
    world.step(round(0.2 / world.step_s))
    assert world.wheel_rpm[0, 0] == 80.0
    world.step(round(0.1 / world.step_s))
    assert world.wheel_rpm[0, 0] == 0.0
    world.command_wheels(1, 30.0, 30.0)  # a new command re-arms it
    world.step(5)
    assert world.wheel_rpm[0, 0] == 30.0


def test_a_free_run_records_no_contact(make_config):
    world = TwinWorld(make_config(robots=[START]))
    world.command_wheels(1, 60.0, 70.0)
    world.step(round(2.0 / world.step_s))
    assert len(world.contacts) == 0


def test_a_robot_driven_into_the_wall_stops_there(make_config):
    config = make_config(
        robots=[{"id": 2, "start_xy_m": [1.0, 0.4], "start_heading_deg": 0.0}],
        robot={"firmware_watchdog_s": 10.0},
    )
    world = TwinWorld(config)
    world.command_wheels(2, 150.0, 150.0)
    world.step(round(3.0 / world.step_s))
    half = config.robot.body_size_m / 2
    x = world.poses()[0, 0]
    assert 1.2 - half - 0.003 < x <= 1.2 - half + twin_settings(config).physics.collision_slop_m
    [contact] = world.contacts.contacts
    assert contact.kind == "robot-wall" and contact.robot_id == 2
    assert contact.point_m[0] == pytest.approx(1.2, abs=2e-3)
    # reaching x = 1.17 from 1.0 at full speed (0.251 m/s) after the lag
    assert 0.6 < contact.start_s < 0.8


def test_a_robot_stalls_against_an_obstacle(make_config):
    config = make_config(
        robots=[{"id": 1, "start_xy_m": [0.3, 0.4], "start_heading_deg": 0.0}],
        obstacles=[{"kind": "rect", "center_m": [0.6, 0.4], "size_m": [0.1, 0.3]}],
        robot={"firmware_watchdog_s": 10.0},
    )
    world = TwinWorld(config)
    world.command_wheels(1, 120.0, 120.0)
    world.step(round(3.0 / world.step_s))
    assert world.poses()[0, 0] < 0.55 - 0.03 + 2e-3
    [contact] = world.contacts.contacts
    assert contact.kind == "robot-obstacle" and contact.other.index == 0


def test_a_robot_pushes_a_parked_one_and_the_contact_is_recorded(make_config):
    config = make_config(
        robots=[
            {"id": 1, "start_xy_m": [0.3, 0.4], "start_heading_deg": 0.0},
            {"id": 3, "start_xy_m": [0.5, 0.4], "start_heading_deg": 90.0},
        ],
        robot={"firmware_watchdog_s": 10.0},
    )
    world = TwinWorld(config)
    world.command_wheels(1, 150.0, 150.0)
    world.command_wheels(3, 0.0, 0.0)
    world.step(round(2.0 / world.step_s))
    poses = world.poses()
    assert poses[0, 0] < poses[1, 0] - config.robot.body_size_m + 2e-3  # never overlap
    kinds = {(c.robot_id, str(c.other)) for c in world.contacts.contacts}
    assert (1, "robot 3") in kinds


def test_concave_obstacles_keep_robots_out_of_their_pocket_walls(make_config):
    c_room = [
        [0.10, 0.15],
        [0.45, 0.15],
        [0.45, 0.18],
        [0.13, 0.18],
        [0.13, 0.62],
        [0.45, 0.62],
        [0.45, 0.65],
        [0.10, 0.65],
    ]
    config = make_config(
        robots=[{"id": 1, "start_xy_m": [0.3, 0.4], "start_heading_deg": 180.0}],
        obstacles=[{"kind": "polygon", "points_m": c_room}],
        robot={"firmware_watchdog_s": 10.0},
    )
    world = TwinWorld(config)
    world.command_wheels(1, 150.0, 150.0)
    world.step(round(2.0 / world.step_s))
    assert world.poses()[0, 0] > 0.13 + 0.03 - 2e-3
    assert len(world.contacts) == 1


def test_runs_are_bitwise_deterministic(make_config):
    def run():
        world = TwinWorld(make_config(robots=[START, {"id": 2, "start_xy_m": [0.7, 0.4]}]))
        world.command_wheels(1, 150, 150)
        world.command_wheels(2, -150, -140)
        world.step(500)
        return world.poses()

    assert np.array_equal(run(), run())


def test_a_setpoint_inside_the_dead_band_does_not_turn_the_wheel(make_config):
    config = make_config(robots=[START], robot={"motor_time_constant_s": 0.0, "motor_dead_band_rpm": 8.0})
    world = TwinWorld(config)
    world.command_wheels(1, 7.9, -7.9)
    world.step(round(0.5 / world.step_s))
    assert np.allclose(world.poses()[0], [0.6, 0.4, math.radians(30.0)], atol=1e-9)
    world.command_wheels(1, 8.0, 8.0)
    world.step(round(0.5 / world.step_s))
    assert world.poses()[0][0] > 0.6


def test_slipping_wheels_drive_that_much_shorter(make_config):
    distances = []
    for slip in (0.0, 0.2):
        config = make_config(robots=[START], robot={"motor_time_constant_s": 0.0, "wheel_slip": slip})
        world = TwinWorld(config)
        world.command_wheels(1, 60.0, 60.0)
        world.step(round(0.4 / world.step_s))
        distances.append(math.hypot(*(world.poses()[0][:2] - [0.6, 0.4])))
    assert distances[1] == pytest.approx(0.8 * distances[0], rel=0.01)


def test_a_robot_with_unequal_wheels_curves_on_the_arc_its_wheels_give(make_config):
    """Equal commands, a larger right wheel and a weaker right motor: the arc of the wheels'
    actual rim speeds, not the commanded straight line."""
    unit = {"wheel_radius_m": [0.0160, 0.0165], "motor_gain": [1.0, 0.98]}
    config = make_config(
        robots=[START],
        robot={"motor_time_constant_s": 0.0, "firmware_watchdog_s": 5.0, "units": {"1": unit}},
    )
    world = TwinWorld(config)
    world.command_wheels(1, 80.0, 80.0)
    world.step(round(0.1 / world.step_s))
    x0, y0, phi0 = world.poses()[0]
    t0 = world.time_s
    world.step(round(1.0 / world.step_s))
    left = 0.0160 * 1.0 * 80 * RPM_TO_RAD_S
    right = 0.0165 * 0.98 * 80 * RPM_TO_RAD_S
    v, w = (left + right) / 2, (right - left) / config.robot.wheel_base_m
    x, y, phi = unicycle_arc(x0, y0, phi0, v, w, world.time_s - t0)
    pose = world.poses()[0]
    assert math.hypot(pose[0] - x, pose[1] - y) < 1e-3
    assert abs(math.degrees(wrap_angle(pose[2] - phi))) < 0.1
    assert math.degrees(w) > 1.0  # it curves: a degree a second and more


def test_a_spread_fleet_is_drawn_from_the_seed_and_a_unit_set_changes_no_other(make_config):
    robots = [{"id": k, "start_xy_m": [0.1 + 0.1 * k, 0.4]} for k in range(1, 10)]
    spread = {"twin": {"robot": {"wheel_radius_spread": 0.01, "motor_gain_spread": 0.03}}}
    config = make_config(robots=robots, backend=spread)
    first = TwinWorld(config, rng=np.random.default_rng(7)).build
    again = TwinWorld(config, rng=np.random.default_rng(7)).build
    other = TwinWorld(config, rng=np.random.default_rng(8)).build
    assert np.array_equal(first.motor_gain, again.motor_gain)
    assert not np.array_equal(first.motor_gain, other.motor_gain)
    gains = np.concatenate(
        [TwinWorld(config, rng=np.random.default_rng(s)).build.motor_gain for s in range(40)]
    )
    assert gains.std() == pytest.approx(0.03, rel=0.15) and gains.mean() == pytest.approx(1.0, abs=0.005)
    radii = first.wheel_radius_m / config.robot.wheel_radius_m - 1
    assert np.abs(radii).max() <= 0.03 and radii.std() > 0.003
    pinned = make_config(robots=robots, robot={"units": {"3": {"motor_gain": [1.0, 1.0]}}}, backend=spread)
    build = TwinWorld(pinned, rng=np.random.default_rng(7)).build
    assert build.motor_gain[2].tolist() == [1.0, 1.0]
    assert np.array_equal(np.delete(build.motor_gain, 2, axis=0), np.delete(first.motor_gain, 2, axis=0))


def test_a_unit_that_is_not_a_robot_id_is_one_line(make_config):
    from stack.config import ConfigError

    with pytest.raises(ConfigError, match=r"robot\.units\.left: expected a robot's id"):
        make_config(robot={"units": {"left": {"motor_gain": [1.0, 1.0]}}})
