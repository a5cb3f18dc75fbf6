"""The open-loop replay on the twin against drives whose poses are known in closed form."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

import numpy as np
import pytest

from run.run_logs import SETTLE_S, RobotLog
from run.wheel_frames import WHEEL_FRAMES_CSV, RobotFrames, read_wheel_frames, write_wheel_frames
from stack.kinematics import RPM_TO_RAD_S
from tests.conftest import build_config
from twin.replay import replay_open_loop
from twin.replay_report import REPLAY_JSON, write_replay_report
from twin.settings import twin_settings

RPM = 60.0
FPS = 30.0


def straight_config(pose_latency_s: float = 0.0, wheel_radius_m: float | None = None):
    """One robot on an empty table, wheels without lag, a radio without delay: a command sent
    on a physics step turns the wheels from that step on."""
    robot: dict = {"motor_time_constant_s": 0.0}
    if wheel_radius_m is not None:
        robot["units"] = {"1": {"wheel_radius_m": [wheel_radius_m, wheel_radius_m]}}
    return build_config(
        robots=[{"id": 1, "start_xy_m": [0.2, 0.4], "start_heading_deg": 0.0}],
        robot=robot,
        radio={"latency_s": 0.0, "latency_jitter_s": 0.0},
        timing={"pose_latency_s": pose_latency_s},
        backend={"twin": {"robot": {"traction_force_n": 1000.0}}},
    )


def straight_log(drive_s: float = 2.0, seen_late_s: float = 0.0, scale: float = 1.0) -> RobotLog:
    """Both wheels at RPM from the first tick for ``drive_s``, then stopped; each pose as a
    camera ``seen_late_s`` behind would have seen a robot whose rims go ``scale`` times the
    nominal speed. The twin's robot sets off one physics step after its wheels turn (its body
    takes its control body's speed through the joints over that step) and stops one step after
    they stop: it drives as long as its wheels, a step behind them."""
    config = straight_config()
    v = scale * RPM * RPM_TO_RAD_S * config.robot.wheel_radius_m
    step_s = twin_settings(config).physics.step_s
    t = np.arange(0, round((drive_s + 1.0) * FPS) + 1) / FPS
    moving = t < drive_s - 1e-9
    driven_s = np.clip(t - seen_late_s - step_s, 0.0, drive_s)
    pose = np.column_stack([0.2 + v * driven_s, np.full_like(t, 0.4), np.zeros_like(t)])
    wheels = np.where(moving[:, None], RPM, 0.0) * np.ones((1, 2))
    return RobotLog(1, t, pose, wheels)


def test_a_straight_drive_replays_to_its_closed_form():
    result = replay_open_loop(straight_config(), [straight_log()])
    robot = result.robots[1]
    assert robot.drive_s == pytest.approx((0.0, 2.0 - 1 / FPS + SETTLE_S))
    assert robot.samples == len(straight_log().drive_rows())
    assert robot.position_rmse_mm < 1e-3 and robot.heading_rmse_deg < 1e-3
    assert result.position_rmse_mm == pytest.approx(robot.position_rmse_mm)
    assert result.sim_s == pytest.approx(3.0, abs=0.01)


def test_a_camera_late_by_its_latency_replays_so_only_with_that_latency():
    """Poses seen 100 ms late: the twin with no pose latency is ahead by v * 100 ms (10 mm at
    0.1 m/s) once the robot has driven that long; with the latency, it is where the log is."""
    late = straight_log(seen_late_s=0.1)
    nominal = replay_open_loop(straight_config(), [late]).robots[1]
    v_mm_s = RPM * RPM_TO_RAD_S * 0.016 * 1e3
    t, rows = late.t_s, late.drive_rows()
    step_s = twin_settings(straight_config()).physics.step_s
    driven_s = np.clip(t[rows] - step_s, 0.0, 2.0)
    ahead = v_mm_s * (driven_s - np.clip(t[rows] - 0.1 - step_s, 0.0, 2.0))
    assert nominal.position_rmse_mm == pytest.approx(math.sqrt(np.mean(ahead**2)), rel=0.02)
    assert replay_open_loop(straight_config(pose_latency_s=0.1), [late]).robots[1].position_rmse_mm < 1e-3


def test_wheels_a_few_percent_wide_replay_on_the_twin_built_so():
    wide = straight_log(scale=1.04)
    nominal = replay_open_loop(straight_config(), [wide]).robots[1]
    true = replay_open_loop(straight_config(wheel_radius_m=0.016 * 1.04), [wide]).robots[1]
    # 4 % of the 0.2 m drive: 8 mm at its end
    assert nominal.final_position_error_mm == pytest.approx(0.04 * 2.0 * RPM * RPM_TO_RAD_S * 16, rel=0.01)
    assert true.position_rmse_mm < 1e-3


def test_a_robot_never_told_to_move_has_no_drive_and_no_figures():
    log = straight_log()
    still = RobotLog(1, log.t_s, np.tile(log.pose[0], (len(log.t_s), 1)), np.zeros_like(log.wheel_rpm))
    result = replay_open_loop(straight_config(), [still])
    assert result.robots[1].drive_s is None and result.robots[1].samples == 0
    assert (
        result.position_rmse_mm is None
        and result.as_json()["robots"]["1"]["open_loop_position_rmse_mm"] is None
    )


def test_a_pose_appears_at_the_tick_its_frame_arrived():
    t = np.array([0.0, 0.01, 0.02, 0.03, 0.04])
    pose = np.array([[0, 0, 0], [0, 0, 0], [1, 0, 0], [1, 0, 0], [2, 0, 0]], dtype=float)
    log = RobotLog(3, t, pose, np.zeros((5, 2)))
    assert log.appeared_s().tolist() == [0.0, 0.0, 0.02, 0.02, 0.04]


def test_a_log_that_does_not_fit_says_what_is_wrong():
    t = np.array([0.0, 0.1, 0.05])
    with pytest.raises(ValueError, match=r"robot 2: row 3 goes back in time \(0.05 s after 0.1 s\)"):
        RobotLog(2, t, np.zeros((3, 3)), np.zeros((3, 2)))
    with pytest.raises(ValueError, match=r"robot 2: 3 times, poses of shape \(3, 2\)"):
        RobotLog(2, np.arange(3.0), np.zeros((3, 2)), np.zeros((3, 2)))
    with pytest.raises(ValueError, match="robot 2: wheel_rpm is not finite everywhere"):
        RobotLog(2, np.arange(3.0), np.zeros((3, 3)), np.full((3, 2), np.nan))
    with pytest.raises(ValueError, match="robot 2: no rows"):
        RobotLog(2, np.zeros(0), np.zeros((0, 3)), np.zeros((0, 2)))
    with pytest.raises(ValueError, match="no robot logs to replay"):
        replay_open_loop(straight_config(), [])
    stranger = RobotLog(9, np.arange(3.0), np.zeros((3, 3)), np.zeros((3, 2)))
    with pytest.raises(ValueError, match=r"robots \[9\] are in the run but not in scenario"):
        replay_open_loop(straight_config(), [stranger])


def test_wheel_frames_sent_late_replay_so_as_sent_and_not_as_ticked():
    """Every tick's wheels handed to the robot 50 ms after the tick (a round of frames before
    them): the robot starts and stops 50 ms late, as a camera 50 ms late would see it. As
    sent, the replay is where the log is; as ticked, 50 ms of driving ahead."""
    late = straight_log(seen_late_s=0.05)
    sent = RobotLog(1, late.t_s, late.pose, late.wheel_rpm, RobotFrames(1, late.t_s + 0.05, late.wheel_rpm))
    assert replay_open_loop(straight_config(), [sent]).robots[1].position_rmse_mm < 1e-3
    ticked = replay_open_loop(straight_config(), [late]).robots[1]
    assert ticked.max_position_error_mm == pytest.approx(RPM * RPM_TO_RAD_S * 16 * 0.05, rel=0.02)


def test_robots_are_replayed_all_as_sent_or_all_as_ticked():
    config = build_config(
        robots=[
            {"id": 1, "start_xy_m": [0.2, 0.2], "start_heading_deg": 0.0},
            {"id": 2, "start_xy_m": [0.2, 0.6], "start_heading_deg": 0.0},
        ]
    )
    log = straight_log()
    one = RobotLog(1, log.t_s, log.pose, log.wheel_rpm, RobotFrames(1, log.t_s, log.wheel_rpm))
    two = RobotLog(2, log.t_s, log.pose + [0.0, 0.2, 0.0], log.wheel_rpm)
    with pytest.raises(ValueError, match=r"robots \[2\] have no wheel frames, the others have"):
        replay_open_loop(config, [one, two])
    with pytest.raises(ValueError, match="robot 2: given robot 1's wheel frames"):
        RobotLog(2, log.t_s, log.pose, log.wheel_rpm, RobotFrames(1, log.t_s, log.wheel_rpm))


@dataclass(frozen=True)
class Sent:
    t_s: float
    robot_id: int
    seq: int
    left_rpm: float
    right_rpm: float
    delivered: bool


def test_wheel_frames_round_trip_and_only_acknowledged_ones_are_read(tmp_path):
    path = tmp_path / WHEEL_FRAMES_CSV
    frames = [
        Sent(100.5, 1, 7, 30.0, -30.0, True),
        Sent(100.52, 2, 8, 10.0, 12.5, False),
        Sent(100.6, 1, 9, 0.0, 0.0, True),
    ]
    assert write_wheel_frames(path, frames, started_s=100.0) == 3
    read = read_wheel_frames(path)
    assert list(read) == [1]  # robot 2's one frame was not acknowledged
    assert read[1].t_s == pytest.approx([0.5, 0.6])
    assert read[1].wheel_rpm.tolist() == [[30.0, -30.0], [0.0, 0.0]]


def test_a_wheel_frames_log_that_does_not_fit_says_what_is_wrong(tmp_path):
    path = tmp_path / WHEEL_FRAMES_CSV
    path.write_text("t_s,robot_id,left_rpm\n0.1,1,3\n")
    with pytest.raises(ValueError, match="not a wheel frames log: no column seq, right_rpm, delivered"):
        read_wheel_frames(path)
    path.write_text("t_s,robot_id,seq,left_rpm,right_rpm,delivered\n0.1,1,1,3,x,1\n")
    with pytest.raises(ValueError, match=r"wheel_frames.csv:2: not a number"):
        read_wheel_frames(path)
    path.write_text("t_s,robot_id,seq,left_rpm,right_rpm,delivered\n0.2,1,1,3,3,1\n0.1,1,2,3,3,1\n")
    with pytest.raises(ValueError, match="robot 1's frames go back in time"):
        read_wheel_frames(path)


class Records:
    """A run's records of one robot, as the mission keeps them."""

    def __init__(self, log: RobotLog) -> None:
        self.log = log

    def robots(self) -> list[int]:
        return [self.log.robot_id]

    def column(self, robot_id: int, name: str) -> np.ndarray:
        columns = {
            "t_s": self.log.t_s,
            "left_rpm": self.log.wheel_rpm[:, 0],
            "right_rpm": self.log.wheel_rpm[:, 1],
        }
        columns |= dict(zip(("x_m", "y_m", "heading_unwrapped_rad"), self.log.pose.T, strict=True))
        return columns[name]


def test_a_table_run_s_report_holds_its_wheel_frames_and_its_replay_as_sent(tmp_path):
    """The radio handed each tick's wheels over 50 ms late, on a clock whose run began at 100 s."""
    late = straight_log(seen_late_s=0.05)
    sent = [
        Sent(100.0 + t + 0.05, 1, k, float(left), float(right), True)
        for k, (t, (left, right)) in enumerate(zip(late.t_s, late.wheel_rpm, strict=True))
    ]
    figures = write_replay_report(
        tmp_path, straight_config(), Records(late), seed=0, sent=sent, started_s=100.0
    )
    assert figures is not None and figures["as_sent"] is True
    assert figures["open_loop"]["open_loop_position_rmse_mm"] < 1e-3
    assert json.loads((tmp_path / REPLAY_JSON).read_text()) == figures
    assert read_wheel_frames(tmp_path / WHEEL_FRAMES_CSV)[1].t_s[0] == pytest.approx(0.05)
    as_ticked = write_replay_report(
        tmp_path, straight_config(), Records(late), seed=0, sent=None, started_s=0.0
    )
    assert as_ticked is not None and as_ticked["as_sent"] is False
    assert as_ticked["open_loop"]["open_loop_position_rmse_mm"] > 1.0
