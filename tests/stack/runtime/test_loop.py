"""The mission loop: a run's ending and the console's, hooks, pacing, and the stop at every end."""

from __future__ import annotations

import math
import threading

import numpy as np
import pytest

from stack.runtime.events import DeviceLost
from stack.runtime.fleet import RobotState
from stack.runtime.loop import CONSOLE, MissionLoop, Pacing
from tests.conftest import build_config

ROBOTS = [
    {"id": 1, "start_xy_m": [0.20, 0.40], "start_heading_deg": 0.0, "goal_xy_m": [0.40, 0.40]},
    {"id": 2, "start_xy_m": [0.20, 0.65], "start_heading_deg": 0.0, "goal_xy_m": [0.40, 0.65]},
]


@pytest.fixture
def mission(twin_mission):
    config = build_config("four_robots", ROBOTS, [], control={"pid": {"linear_speed_m_s": 0.05}})
    twin, mission = twin_mission(config)
    mission.survey()
    mission.commands.plan_all()
    mission.commands.start_all()
    mission.twin = twin
    return mission


def test_a_run_ends_once_every_robot_is_settled_with_the_hooks_run_round_every_tick(mission):
    loop = MissionLoop(mission)
    before, after, progress = [], [], []
    loop.between_ticks.append(lambda: before.append(mission.view().iteration))
    loop.after_tick.append(lambda: after.append(mission.view().iteration))
    report = loop.run(120.0, progress.append)
    assert mission.clock.ended_by == "finished" and all(r.reached for r in report.robots.values())
    ticks = mission.view().iteration
    assert report.iterations == ticks == len(after) == len(progress)
    # before every tick, and once more: the round that found the robots settled
    assert before == list(range(ticks + 1)) and after == list(range(1, ticks + 1))
    assert progress == sorted(progress) and progress[-1] == pytest.approx(report.duration_s)
    stops = mission.snapshot().stops
    assert set(stops) == {1, 2} and all(s["confirmed"] for s in stops.values())


def test_out_of_time_the_robots_still_driving_fail_and_are_stopped(mission):
    report = MissionLoop(mission).run(1.0)
    assert mission.clock.ended_by == "time ran out"
    assert report.duration_s == pytest.approx(1.0, abs=0.05)
    assert {r.state for r in report.robots.values()} == {"failed"}
    assert {r.reason for r in report.robots.values()} == {"time ran out after 1 s"}
    mission.twin.advance_to(mission.twin.world.time_s + 0.3)
    assert np.all(mission.twin.world.wheel_target_rpm == 0)


def test_the_console_s_loop_goes_on_past_the_goals_until_stopped_and_says_why(mission):
    loop = MissionLoop(mission, ending=CONSOLE)
    settled_at: list[int] = []

    def after() -> None:
        if mission.settled() and not settled_at:
            settled_at.append(mission.view().iteration)
        if settled_at and mission.view().iteration == settled_at[0] + 30:
            loop.stop("reset")

    loop.after_tick.append(after)
    loop.run()
    assert mission.clock.ended_by == "reset" and mission.view().iteration == settled_at[0] + 30
    assert {s.state for s in mission.snapshot().slots.values()} == {RobotState.DONE}


def test_after_a_loss_the_console_s_loop_stops_the_robots_and_goes_on(mission):
    loop = MissionLoop(mission, ending=CONSOLE)
    lost: list[int] = []

    def after() -> None:
        if mission.view().iteration == 30:
            mission.commands.lost = DeviceLost(1.0, "camera", "unplugged")
            mission.bus.publish(mission.commands.lost)
            lost.append(mission.view().iteration)
        if mission.view().iteration == 60:
            loop.stop("reconnect")

    loop.after_tick.append(after)
    loop.run()
    assert lost == [30] and mission.clock.ended_by == "reconnect" and mission.view().iteration == 60
    # stopped where they were: routed, to start again once the devices are back
    assert {s.state for s in mission.snapshot().slots.values()} == {RobotState.ROUTED}


def test_paused_the_hooks_run_and_no_tick_happens(mission):
    pacing = Pacing(None)
    pacing.pause()
    loop = MissionLoop(mission, pacing=pacing, ending=CONSOLE)
    rounds: list[int] = []

    def paused() -> None:
        rounds.append(mission.view().iteration)
        if len(rounds) == 5:
            loop.stop("closed")

    loop.while_paused.append(paused)
    loop.run()
    assert rounds == [0] * 5 and mission.view().iteration == 0


def test_a_tick_that_raises_still_stops_every_robot(mission):
    for _ in range(30):
        mission.tick()
    assert np.any(mission.twin.world.wheel_target_rpm != 0)
    loop = MissionLoop(mission)
    loop.after_tick.append(lambda: 1 / 0)
    with pytest.raises(ZeroDivisionError):
        loop.run(60.0)
    assert set(mission.snapshot().stops) == {1, 2}
    mission.twin.advance_to(mission.twin.world.time_s + 0.3)
    assert np.all(mission.twin.world.wheel_target_rpm == 0)


def test_pacing_waits_for_the_wall_and_a_wake_cuts_the_wait_short():
    pacing = Pacing(1e-3)  # a simulated second every thousand wall seconds
    wake = threading.Event()
    pacing.hold(0.0, wake)  # the first tick sets the origin
    waiter = threading.Thread(target=pacing.hold, args=(1.0, wake))
    waiter.start()
    waiter.join(0.2)
    assert waiter.is_alive()  # it means to wait a thousand seconds
    wake.set()
    waiter.join(30)
    assert not waiter.is_alive()


@pytest.mark.parametrize("speed", [0.0, -1.0, math.inf, math.nan])
def test_a_speed_that_cannot_pace_is_refused(speed):
    with pytest.raises(ValueError, match="speed must be a positive number"):
        Pacing(speed)
    pacing = Pacing(1.0)
    with pytest.raises(ValueError, match="speed must be a positive number"):
        pacing.speed = speed
    assert pacing.speed == 1.0
