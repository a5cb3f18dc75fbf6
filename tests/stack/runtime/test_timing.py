"""The loop at its own rate on stale poses, and the pose predictor: against the twin's truth
and against closed-form motion."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stack.config import ConfigError, load_config
from stack.runtime.events import Ticked
from stack.runtime.prediction import PosePredictor
from tests.conftest import build_config

ROBOT = [{"id": 1, "start_xy_m": [0.20, 0.40], "start_heading_deg": 0.0, "goal_xy_m": [1.00, 0.40]}]
TABLE = {"pose_latency_s": 0.076, "perception_rate_hz": 23.0, "control_period_s": 0.0122}


def test_prediction_follows_a_constant_arc():
    predictor = PosePredictor(2)
    v, w = np.array([0.05, 0.05]), np.array([0.0, 1.0])
    for k in range(10):
        predictor.record(0.01 * k, v, w)
    start = np.array([[0.1, 0.2, 0.0], [0.1, 0.2, 0.5]])
    moved = predictor.predict(start, np.array([0.0, 0.02]), 0.1)
    assert moved[0] == pytest.approx([0.1 + 0.05 * 0.1, 0.2, 0.0])
    r, t = 0.05 / 1.0, 0.08  # the second robot's pose is from 0.02 s: 0.08 s of arc
    expected = [
        0.1 + r * (math.sin(0.5 + t) - math.sin(0.5)),
        0.2 - r * (math.cos(0.5 + t) - math.cos(0.5)),
        0.58,
    ]
    assert moved[1] == pytest.approx(expected, abs=1e-7)  # the midpoint rule, 10 ms steps


def test_prediction_to_the_wheels_goes_through_the_radio_s_delay_and_the_lag():
    lag, lead = 0.1, np.array([0.01, 0.03])
    predictor = PosePredictor(2, lead_s=lead, lag_s=lag)
    v, w = np.array([0.05, 0.0]), np.array([0.0, 2.0])
    for k in range(20):  # a step from rest at 0 s, held
        predictor.record(0.01 * k, v, w)
    since, now = np.array([0.05, 0.12]), 0.2
    moved = predictor.predict(np.zeros((2, 3)), since, now, to_wheels=True)

    def lagged(a: float, b: float) -> float:
        """The integral from a to b of 1 - exp(-t / lag): a unit step through the lag."""
        return (b - a) - lag * (math.exp(-a / lag) - math.exp(-b / lag))

    # what the pose had not seen yet: the commands sent from its time less the lead, to now
    assert moved[0] == pytest.approx([0.05 * lagged(0.05 - 0.01, now), 0.0, 0.0], abs=1e-9)
    assert moved[1] == pytest.approx([0.0, 0.0, 2.0 * lagged(0.12 - 0.03, now)], abs=1e-9)
    # to now, as commanded, the same history moves the poses over [since, now] alone
    now_only = predictor.predict(np.zeros((2, 3)), since, now)
    assert now_only[0, 0] == pytest.approx(0.05 * (now - 0.05))


def reach_with(twin_mission, latency_s: float, prediction: str) -> tuple[bool, float | None]:
    """One robot with a 90 ms wheel lag that must first turn a quarter, then drive 0.3 m."""
    robot = [{"id": 1, "start_xy_m": [0.20, 0.40], "start_heading_deg": 90.0, "goal_xy_m": [0.50, 0.40]}]
    config = build_config(
        "four_robots",
        robot,
        [],
        control={"pid": {"linear_speed_m_s": 0.04}},
        timing={"pose_latency_s": latency_s, "pose_prediction": prediction},
        robot={"motor_time_constant_s": 0.09},
    )
    _, mission = twin_mission(config, feedback="truth")
    mission.survey()
    mission.commands.plan_all()
    mission.commands.start_all()
    (figures,) = mission.run(30.0).robots.values()
    return figures.reached, figures.time_to_goal_s


def test_poses_moved_to_the_wheels_keep_the_heading_loop_stable_on_a_late_camera(twin_mission):
    # the heading PID's 7.4 (rad/s)/rad on poses 0.25 s old turns the robot to and fro in
    # place for good; on those poses moved to the wheels it drives as on fresh ones, and its
    # goal is seen reached a pose's age later (within two frames)
    assert reach_with(twin_mission, 0.25, "none") == (False, None)
    reached, late = reach_with(twin_mission, 0.25, "wheels")
    _, fresh = reach_with(twin_mission, 0.0, "wheels")
    assert reached and late == pytest.approx(fresh + 0.25, abs=2 / 30)


def run_with(twin_mission, seconds: float, **timing):
    config = build_config(
        "four_robots", ROBOT, [], control={"pid": {"linear_speed_m_s": 0.04}}, timing=timing
    )
    twin, mission = twin_mission(config, feedback="truth")
    errors = []

    def score(event: Ticked) -> None:
        errors.append(float(np.hypot(*(event.poses[0, :2] - twin.truth()[0, :2]))))

    mission.bus.subscribe(score, Ticked)
    mission.survey()
    mission.commands.plan_all()
    mission.commands.start_all()
    report = mission.run(seconds)
    return report, np.array(errors[len(errors) // 4 :])


def test_the_loop_runs_at_its_own_period_on_poses_of_the_perception_rate(twin_mission):
    report, errors = run_with(twin_mission, 6.0, **TABLE)
    timing = report.timing
    assert timing["control_period_s"] == pytest.approx(0.0122, rel=0.01)
    assert timing["pose_rate_hz"] == pytest.approx(23.0, rel=0.02)
    # a pose is 76 ms old when it arrives and is used until the next: picks of the newest
    # frame at 23 Hz are one or two camera frames apart
    assert 0.076 + 0.5 / 30 < timing["pose_age_mean_s"] < 0.076 + 1 / 23
    assert 0.076 + 1 / 23 < timing["pose_age_max_s"] <= 0.076 + 2 / 30 + 1e-6
    assert report.iterations == pytest.approx(6.0 / 0.0122, abs=2)
    # the robot drives on meanwhile: at 40 mm/s a 0.1 s old pose is about 4 mm behind
    assert 0.002 < np.median(errors) < 0.006


def test_prediction_takes_most_of_a_pose_s_age_away(twin_mission):
    _, stale = run_with(twin_mission, 6.0, **TABLE, pose_prediction="none")
    report, predicted = run_with(twin_mission, 6.0, **TABLE, pose_prediction="now")
    assert report.timing["pose_prediction"] == "now"
    assert np.median(predicted) < 0.35 * np.median(stale)


def test_a_filter_that_pushes_robots_bends_on_poses_moved_to_now(twin_mission):
    # the barriers push robots aside: on a pose that stands still while the camera stalls
    # they would push on, so they get the poses moved forward by the commands sent since,
    # though the controllers (timing.pose_prediction "none") steer on the measured ones
    config = build_config(
        "four_robots",
        ROBOT,
        [],
        control={"pid": {"linear_speed_m_s": 0.04}},
        timing={**TABLE, "pose_prediction": "none"},
        safety={"filter": "barriers"},
    )
    twin, mission = twin_mission(config, feedback="truth")
    filtered, measured = [], []
    bend = mission._parts.safety.bend

    def spy(poses, v, w, t_s):
        filtered.append(float(np.hypot(*(poses[0, :2] - twin.truth()[0, :2]))))
        measured.append(float(np.hypot(*(np.array(mission.view().robots[0].pose[:2]) - twin.truth()[0, :2]))))
        return bend(poses, v, w, t_s)

    mission._parts.safety.bend = spy
    mission.survey()
    mission.commands.plan_all()
    mission.commands.start_all()
    report = mission.run(6.0)
    assert report.timing["pose_prediction"] == "none"
    filtered_error, measured_error = (np.median(e[len(e) // 4 :]) for e in (filtered, measured))
    assert 0.002 < measured_error < 0.006  # a 0.1 s old pose, 4 mm behind
    assert filtered_error < measured_error / 3


def test_the_reference_profile_lays_the_table_s_timing_over_a_scenario():
    config = load_config("maze", profile="reference_table")
    assert (config.timing.pose_latency_s, config.timing.perception_rate_hz) == (0.076, 23.0)
    assert config.timing.control_period_s == 0.0122
    assert config.scenario.name == "maze"
    with pytest.raises(
        ConfigError,
        match="unknown profile 'table'; known: hidden_table, reference_lab, reference_table, webcam",
    ):
        load_config("maze", profile="table")


@pytest.mark.parametrize(
    ("timing", "message"),
    [
        (
            {"perception_rate_hz": 40.0},
            "timing.perception_rate_hz: expected at most the camera's 30.0 frames/s",
        ),
        ({"control_period_s": 0.001}, "timing.control_period_s: expected at least the physics step"),
        ({"pose_prediction": "now"}, 'timing.pose_prediction: "now" needs timing.control_period_s'),
    ],
)
def test_timing_mistakes_name_the_key(timing, message):
    with pytest.raises(ConfigError, match=message):
        build_config(timing=timing)
