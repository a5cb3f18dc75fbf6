"""The mission loop on the twin: meetings end without contact, commands refuse wrong states,
watchdogs stop robots, every way out of the loop stops every robot."""

from __future__ import annotations

import numpy as np
import pytest

from stack.messages import WheelCommand
from stack.runtime.events import HoldChanged, RobotFinished, RoutePlanned, StateChanged
from stack.runtime.fleet import CommandRefused, RobotState
from stack.safety.holds import CAMERA, RADIO, STALE_POSE
from stack.safety.monitor import CircleRules
from tests.conftest import build_config
from twin.backend import TwinBackend

FAST = {"pid": {"linear_speed_m_s": 0.04}}
CORRIDOR = [
    {"kind": "rect", "center_m": [0.60, 0.24], "size_m": [0.70, 0.02]},
    {"kind": "rect", "center_m": [0.60, 0.56], "size_m": [0.70, 0.02]},
]


def four_robots():
    return build_config("four_robots", control=FAST)


def test_a_head_on_swap_in_a_corridor_ends_without_contact(twin_mission):
    robots = [
        {"id": 1, "start_xy_m": [0.30, 0.40], "start_heading_deg": 0.0, "goal_xy_m": [0.90, 0.40]},
        {"id": 2, "start_xy_m": [0.90, 0.40], "start_heading_deg": 180.0, "goal_xy_m": [0.30, 0.40]},
    ]
    twin, mission = twin_mission(build_config("four_robots", robots, CORRIDOR, control=FAST))
    mission.survey()
    mission.commands.plan_all()
    mission.commands.start_all()
    report = mission.run(240.0)
    assert all(r.reached for r in report.robots.values()), report.robots
    assert len(twin.world.contacts) == 0
    reasons = {h["reason"] for h in report.holds}
    assert "front_front" in reasons  # they did meet head on ...
    assert any(h["ended_by"] == "replanned" for h in report.holds)  # ... and one went round
    assert "yield" in reasons  # while the other stood still
    assert sum(r.replans for r in report.robots.values()) == 1  # not round and round each other


def test_a_robot_boxed_in_a_parked_one_s_lane_steps_back_before_it_goes_round(twin_mission):
    # 2 is parked right in 1's lane, nearer than a full-width pass round it can begin
    from stack.occupancy import robot_radius_m

    robots = [
        {"id": 1, "start_xy_m": [0.40, 0.40], "start_heading_deg": 0.0, "goal_xy_m": [0.90, 0.40]},
        {"id": 2, "start_xy_m": [0.49, 0.42], "start_heading_deg": 90.0},
    ]
    config = build_config("four_robots", robots, [], control=FAST)
    twin, mission = twin_mission(config)
    planned = []
    mission.bus.subscribe(planned.append, RoutePlanned)
    mission.survey()
    mission.commands.plan_all()
    mission.commands.start_all()
    report = mission.run(120.0)
    assert report.robots[1].reached and len(twin.world.contacts) == 0
    replans = [e for e in planned if e.replanned]
    assert len(replans) == 1, "one replan, not one every few seconds"
    first, second = replans[0].result.route[:2]
    parked = np.array([0.49, 0.42])
    safety = config.safety
    gap = config.safety.settings(CircleRules, "circle_rules").min_gap_m
    pass_from = 2 * robot_radius_m(config) + gap + safety.pass_clearance_m
    assert np.linalg.norm(second - parked) == pytest.approx(pass_from, abs=1e-6)
    away = (first - parked) / np.linalg.norm(first - parked)
    assert np.dot(second - first, away) == pytest.approx(np.linalg.norm(second - first)), "straight back"


def test_four_robots_crossing_reach_their_goals_without_contact(twin_mission):
    twin, mission = twin_mission(four_robots())
    events = []
    mission.bus.subscribe(events.append, RoutePlanned, RobotFinished, HoldChanged)
    mission.survey()
    mission.commands.plan_all()
    assert {(c["robots"][0], c["robots"][1]) for c in mission.snapshot().crossings} >= {(1, 2)}
    mission.commands.start_all()
    report = mission.run(240.0)
    assert [r.reached for r in report.robots.values()] == [True] * 4
    assert len(twin.world.contacts) == 0
    assert all(h["end_s"] is not None for h in report.holds)  # nobody wedged for good
    assert max(r.replans for r in report.robots.values()) <= 2
    # the listeners heard every plan, every finish and both ends of every hold
    planned = [e for e in events if isinstance(e, RoutePlanned)]
    assert len(planned) == 4 + sum(r.replans for r in report.robots.values())
    assert sorted(e.robot_id for e in events if isinstance(e, RobotFinished) and e.reached) == [1, 2, 3, 4]
    assert sum(isinstance(e, HoldChanged) for e in events) == 2 * len(report.holds)


def test_a_robot_at_its_goal_keeps_its_place_when_pushed_off_it(twin_mission):
    """A robot that is done and pushed off its goal (by hand here; in a crowd, by the barriers
    making way for another) drives back and stands again; it stays done, and a nudge within
    twice its goal's tolerance does not set it moving."""
    config = four_robots()
    twin, mission = twin_mission(config)
    mission.survey()
    mission.commands.plan_all()
    mission.commands.start_all()
    assert all(r.reached for r in mission.run(240.0).robots.values())
    goal = np.array(next(r.goal_xy_m for r in config.scenario.robots if r.id == 1))
    tolerance = config.control.goal_tolerance_m
    twin.world.nudge(1, 0.0, 1.5 * tolerance)
    for _ in range(30):
        mission.tick()
    assert twin.world.wheel_target_rpm[0].tolist() == [0.0, 0.0]  # within twice: it stands
    twin.world.nudge(1, 0.06, 0.0)
    for _ in range(20 * 30):
        mission.tick()
    point = mission._parts.controller.control_point(twin.world.poses())[0]
    assert np.hypot(*(point - goal)) <= tolerance
    assert mission.snapshot().slots[1].state == RobotState.DONE
    assert twin.world.wheel_target_rpm[0].tolist() == [0.0, 0.0]
    assert len(twin.world.contacts) == 0


def test_commands_refuse_what_does_not_fit_the_state(twin_mission):
    _, mission = twin_mission(four_robots())
    commands = mission.commands
    with pytest.raises(CommandRefused, match="no map yet: survey the table first"):
        commands.plan(1, (0.5, 0.5))
    mission.survey()
    with pytest.raises(CommandRefused, match="robot 1 is idle, not routed: plan a route first"):
        commands.start(1)
    with pytest.raises(CommandRefused, match=r"no robot 9: the robots are \[1, 2, 3, 4\]"):
        commands.stop(9)
    with pytest.raises(
        CommandRefused, match="robot 2 is idle: only a robot held by the monitor can be overridden"
    ):
        commands.override(2)
    with pytest.raises(CommandRefused, match=r"robot 1: goal \(0\.600, 0\.400\) m is inside an obstacle"):
        commands.plan(1, (0.60, 0.40))
    result = commands.plan(1, (0.50, 0.20))
    assert result.solved and mission.snapshot().slots[1].state == RobotState.ROUTED
    commands.start(1)
    with pytest.raises(CommandRefused, match="robot 1 is running: stop it before driving it by hand"):
        commands.drive(1, 0.05, 0.0)
    with pytest.raises(CommandRefused, match="robot 1 is running: stop it before planning a new route"):
        commands.plan(1, (0.3, 0.3))
    commands.stop(1)
    assert mission.snapshot().slots[1].state == RobotState.ROUTED
    with pytest.raises(CommandRefused, match="robot 3 is idle: it is not moving"):
        commands.stop(3)
    with pytest.raises(CommandRefused, match="beyond the robot's 0.251 m/s"):
        commands.drive(3, 0.5, 0.0)
    with pytest.raises(CommandRefused, match="w must be a finite number, got nan"):
        commands.drive(3, 0.0, float("nan"))


def test_commands_from_another_thread_run_between_ticks(twin_mission):
    _, mission = twin_mission(four_robots())
    mission.survey()
    changes = []
    mission.bus.subscribe(changes.append, StateChanged)
    planned = mission.commands.submit("plan", 1, (0.50, 0.20))
    refused = mission.commands.submit("start", 2)
    assert not planned.done()  # nothing runs until the loop takes it
    assert mission.commands.run_pending() == 2
    assert planned.result().solved
    with pytest.raises(CommandRefused, match="robot 2 is idle, not routed"):
        refused.result()
    assert [(c.robot_id, c.previous, c.state) for c in changes] == [(1, "idle", "routed")]
    with pytest.raises(CommandRefused, match="no command 'run_pending'"):
        mission.commands.submit("run_pending")


def test_manual_drive_lapses_after_the_dead_man_timeout(twin_mission):
    twin, mission = twin_mission(four_robots())
    mission.survey()
    mission.clock.begin()  # as the loop does
    mission.commands.drive(4, 0.05, 0.0)
    for _ in range(3):  # robot 4's frame is the fourth of each round: 30 ms + latency
        mission.tick()
    left, right = twin.world.wheel_target_rpm[3]
    assert left == pytest.approx(right) and left > 0
    for _ in range(round(0.7 * 30)):
        mission.tick()
    assert twin.world.wheel_target_rpm[3].tolist() == [0.0, 0.0]


def open_holds(mission):
    """The holds the safety filter has open, by robot, as the mission's view shows them."""
    return {r.id: r.hold for r in mission.view().robots if r.hold is not None}


def shown(mission):
    return {r.id: r.state for r in mission.view().robots}


def test_a_robot_out_of_sight_is_stopped_and_a_dead_camera_stops_all(twin_mission):
    config = four_robots()
    twin, mission = twin_mission(config, feedback="camera")
    mission.survey()
    mission.commands.plan_all()
    mission.commands.start_all()
    mission.clock.begin()  # as the loop does
    for _ in range(30):
        mission.tick()
    assert all(s.state == RobotState.RUNNING for s in mission.snapshot().slots.values())
    assert not open_holds(mission)
    # robot 2's marker is covered: perception stops seeing it
    twin.camera.renderer.hidden = {2}
    for _ in range(round(config.safety.pose_timeout_s * config.camera.fps) + 3):
        mission.tick()
    assert open_holds(mission)[2].reason == STALE_POSE
    assert shown(mission)[2] == "held"
    last = mission.snapshot().records.rows(2)[-1]
    assert (last.left_rpm, last.right_rpm) == (0.0, 0.0)
    # the camera stops delivering frames: it drops each one
    renderer = twin.camera.renderer
    renderer.effects = renderer.effects.model_copy(update={"drop_prob": 1.0})
    for _ in range(round(config.safety.camera_timeout_s * config.camera.fps) + 3):
        mission.tick()
    assert mission.lost is not None and mission.lost.what == "camera"
    assert {h.reason for h in open_holds(mission).values()} == {CAMERA}
    mission.clock.sleep_until(mission.clock.now() + 0.1)
    assert np.all(twin.world.wheel_target_rpm == 0.0)


def test_robots_the_radio_cannot_reach_are_held_until_it_can_again(twin_mission):
    twin, mission = twin_mission(four_robots())
    mission.survey()
    mission.commands.plan_all()
    mission.commands.start_all()
    mission.clock.begin()  # as the loop does
    twin.radio.config = twin.radio.config.model_copy(update={"loss_prob": 1.0})
    for _ in range(15):
        mission.tick()
    assert set(shown(mission).values()) == {"held"}
    assert {h.reason for h in open_holds(mission).values()} == {RADIO}
    twin.radio.config = twin.radio.config.model_copy(update={"loss_prob": 0.0})
    for _ in range(10):
        mission.tick()
    assert not open_holds(mission)
    assert all(s.state == RobotState.RUNNING for s in mission.snapshot().slots.values())


class Boom(RuntimeError):
    pass


def test_every_robot_gets_a_stop_when_the_loop_dies(twin_mission):
    twin, mission = twin_mission(four_robots())
    mission.survey()
    mission.commands.plan_all()
    mission.commands.start_all()
    ticks = []

    def explode(event):
        ticks.append(event)
        if len(ticks) == 60:
            raise Boom("a listener failed")

    from stack.runtime.events import Ticked

    mission.bus.subscribe(explode, Ticked)
    with pytest.raises(Boom):
        mission.run(60.0)
    assert any(row.left_rpm != 0.0 for row in ticks[-1].rows.values())  # they were driving ...
    assert np.all(twin.world.wheel_target_rpm == 0.0)  # ... and the stop reached every one
    stops = mission.snapshot().stops
    assert all(stop["confirmed"] for stop in stops.values()) and set(stops) == {1, 2, 3, 4}
    assert all(h.end_s is not None for h in mission.snapshot().holds)


def test_a_stop_lost_on_the_air_is_sent_again_until_it_is_confirmed(make_config):
    from stack.runtime.stopping import stop_and_confirm

    config = make_config(
        robots=[r.model_dump() for r in four_robots().scenario.robots], radio={"loss_prob": 0.5}
    )
    twin = TwinBackend(config, seed=3)
    twin.radio.send_wheels([WheelCommand(rid, 40.0, 40.0) for rid in (1, 2, 3, 4)])
    twin.advance_to(0.2)
    stops = stop_and_confirm(twin.radio, twin.clock)
    assert all(s.confirmed for s in stops.values()), stops
    assert sum(s.attempts for s in stops.values()) > 4, "half the frames are lost: some stops went twice"
    assert np.all(twin.world.wheel_target_rpm == 0.0)


def test_a_stop_that_cannot_be_confirmed_says_so(make_config):
    from stack.runtime.stopping import stop_and_confirm

    config = make_config(
        robots=[r.model_dump() for r in four_robots().scenario.robots], radio={"loss_prob": 1.0}
    )
    twin = TwinBackend(config)
    started = twin.clock.now()
    stops = stop_and_confirm(twin.radio, twin.clock, timeout_s=0.5)
    assert not any(s.confirmed for s in stops.values())
    assert all(s.last_status == "lost" and s.attempts > 1 for s in stops.values())
    assert twin.clock.now() - started == pytest.approx(0.5, abs=0.02)


def test_a_failed_survey_says_what_was_missing(twin_mission):
    from stack.runtime.errors import SurveyFailed

    config = four_robots()
    twin, mission = twin_mission(config, feedback="camera")
    twin.camera.renderer.hidden = {3}
    with pytest.raises(SurveyFailed, match=r"survey failed after 5 frames: robots \[3\] not seen"):
        mission.survey(max_frames=5)
