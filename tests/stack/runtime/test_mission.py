"""The mission loop on the twin: meetings end without contact, commands refuse wrong states,
watchdogs stop robots."""

from __future__ import annotations

import numpy as np
import pytest

from stack.config import config_from_dict, load_config
from stack.runtime.mission import CommandRefused, Mission, RobotState
from stack.safety.monitor import HoldReason
from twin.backend import TwinBackend


def config_with(name="four_robots", robots=None, obstacles=None, speed=0.04, **sections):
    tree = load_config(name).model_dump(mode="json")
    tree["control"]["linear_speed_m_s"] = speed
    if robots is not None:
        tree["scenario"]["robots"] = robots
    if obstacles is not None:
        tree["scenario"]["obstacles"] = obstacles
    for section, values in sections.items():
        tree[section].update(values)
    return config_from_dict(tree)


def mission_on_twin(config, truth=True, seed=0):
    backend = TwinBackend(config, seed=seed)
    mission = Mission(
        config, backend.camera, backend.radio, backend.clock, truth=backend.truth if truth else None
    )
    return backend, mission


CORRIDOR = [
    {"kind": "rect", "center_m": [0.60, 0.24], "size_m": [0.70, 0.02]},
    {"kind": "rect", "center_m": [0.60, 0.56], "size_m": [0.70, 0.02]},
]


def test_a_head_on_swap_in_a_corridor_ends_without_contact():
    robots = [
        {"id": 1, "start_xy_m": [0.30, 0.40], "start_heading_deg": 0.0, "goal_xy_m": [0.90, 0.40]},
        {"id": 2, "start_xy_m": [0.90, 0.40], "start_heading_deg": 180.0, "goal_xy_m": [0.30, 0.40]},
    ]
    backend, mission = mission_on_twin(config_with(robots=robots, obstacles=CORRIDOR))
    try:
        mission.survey()
        mission.plan_all()
        mission.start_all()
        report = mission.run(240.0)
    finally:
        mission.close()
    assert all(r["reached"] for r in report.robots.values()), report.robots
    assert len(backend.world.contacts) == 0
    reasons = {h["reason"] for h in report.holds}
    assert "front_front" in reasons  # they did meet head on ...
    assert any(h["ended_by"] == "replanned" for h in report.holds)  # ... and one went round
    assert "yield" in reasons  # while the other stood still
    assert sum(r["replans"] for r in report.robots.values()) == 1  # not round and round each other


def test_four_robots_crossing_reach_their_goals_without_contact():
    backend, mission = mission_on_twin(config_with())
    try:
        mission.survey()
        mission.plan_all()
        assert {(c["robots"][0], c["robots"][1]) for c in (x.as_json() for x in mission.crossings)} >= {
            (1, 2)
        }
        mission.start_all()
        report = mission.run(240.0)
    finally:
        mission.close()
    assert [r["reached"] for r in report.robots.values()] == [True] * 4
    assert len(backend.world.contacts) == 0
    assert all(h["end_s"] is not None for h in report.holds)  # nobody wedged for good
    assert max(r["replans"] for r in report.robots.values()) <= 2


def test_commands_refuse_what_does_not_fit_the_state():
    backend, mission = mission_on_twin(config_with())
    try:
        with pytest.raises(CommandRefused, match="no map yet: survey the table first"):
            mission.plan(1, (0.5, 0.5))
        mission.survey()
        with pytest.raises(CommandRefused, match="robot 1 is idle, not routed: plan a route first"):
            mission.start(1)
        with pytest.raises(CommandRefused, match=r"no robot 9: the robots are \[1, 2, 3, 4\]"):
            mission.stop(9)
        with pytest.raises(
            CommandRefused, match="robot 2 is idle: only a robot held by the monitor can be overridden"
        ):
            mission.override(2)
        with pytest.raises(CommandRefused, match=r"robot 1: goal \(0\.600, 0\.400\) m is inside an obstacle"):
            mission.plan(1, (0.60, 0.40))
        result = mission.plan(1, (0.50, 0.20))
        assert result.solved and mission.slots[1].state == RobotState.ROUTED
        mission.start(1)
        with pytest.raises(CommandRefused, match="robot 1 is running: stop it before driving it by hand"):
            mission.drive(1, 0.05, 0.0)
        with pytest.raises(CommandRefused, match="robot 1 is running: stop it before planning a new route"):
            mission.plan(1, (0.3, 0.3))
        mission.stop(1)
        assert mission.slots[1].state == RobotState.ROUTED
        with pytest.raises(CommandRefused, match="robot 3 is idle: it is not moving"):
            mission.stop(3)
        with pytest.raises(CommandRefused, match="beyond the robot's 0.251 m/s"):
            mission.drive(3, 0.5, 0.0)
    finally:
        mission.close()


def test_manual_drive_lapses_after_the_dead_man_timeout():
    backend, mission = mission_on_twin(config_with())
    try:
        mission.survey()
        mission.started_s = backend.clock.now()
        mission.drive(4, 0.05, 0.0)
        for _ in range(3):  # robot 4's frame is the fourth of each round: 30 ms + latency
            mission.tick()
        left, right = backend.world.wheel_target_rpm[3]
        assert left == pytest.approx(right) and left > 0
        for _ in range(round(0.7 * 30)):
            mission.tick()
        assert backend.world.wheel_target_rpm[3].tolist() == [0.0, 0.0]
    finally:
        mission.close()


def test_a_robot_out_of_sight_is_stopped_and_a_dead_camera_stops_all():
    config = config_with()
    backend, mission = mission_on_twin(config, truth=False)
    try:
        mission.survey()
        mission.plan_all()
        mission.start_all()
        mission.started_s = backend.clock.now()
        for _ in range(30):
            mission.tick()
        assert all(s.state == RobotState.RUNNING for s in mission.slots.values())
        # robot 2's pose goes stale: pretend perception has not seen it for a while
        mission.last_seen_s[1] = backend.clock.now() - 1.0
        mission._control(backend.clock.now())
        assert mission.slots[2].state == RobotState.HELD
        assert mission.monitor.open[2].reason == HoldReason.STALE_POSE
        assert mission.records.rows(2)[-1][12:14] == (0.0, 0.0)  # its wheels are told to stop
        # the camera stops delivering frames
        later = backend.clock.now() + config.safety.camera_timeout_s + 0.1
        mission._control(later)
        assert mission.camera_stopped
        assert all(s.state == RobotState.HELD for s in mission.slots.values())
        backend.clock.sleep_until(later + 0.1)
        assert np.all(backend.world.wheel_target_rpm == 0.0)
    finally:
        mission.close()


def test_robots_the_radio_cannot_reach_are_held_until_it_can_again():
    backend, mission = mission_on_twin(config_with())
    try:
        mission.survey()
        mission.plan_all()
        mission.start_all()
        mission.started_s = backend.clock.now()
        backend.radio.config = backend.radio.config.model_copy(update={"loss_prob": 1.0})
        for _ in range(15):
            mission.tick()
        assert all(s.state == RobotState.HELD for s in mission.slots.values())
        assert {h.reason for h in mission.monitor.open.values()} == {HoldReason.RADIO}
        backend.radio.config = backend.radio.config.model_copy(update={"loss_prob": 0.0})
        for _ in range(10):
            mission.tick()
        assert all(s.state == RobotState.RUNNING for s in mission.slots.values())
    finally:
        mission.close()
