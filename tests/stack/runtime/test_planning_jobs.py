"""Plans beside the loop: the loop ticks while a plan runs, the route is installed between two
ticks, a plan can be cancelled, and a robot that moved on meanwhile keeps what it has."""

from __future__ import annotations

import os
import time

import pytest

from stack.runtime.fleet import CommandRefused, RobotState
from stack.runtime.loop import CONSOLE, MissionLoop, Pacing
from stack.runtime.planning_jobs import NICENESS
from tests.conftest import build_config

BIG = {"nodes": 20000, "time_limit_s": None}
"""A plan of seconds (the reference's kind of setting)."""


def surveyed(twin_mission):
    _, mission = twin_mission(build_config("four_robots", control={"pid": {"linear_speed_m_s": 0.04}}))
    mission.survey()
    mission.clock.begin()  # as the loop does
    return mission


PACED = 4.0
"""Simulated seconds per wall second of a loop paced as the console paces it: the plan then
runs below the loop's priority, and has the cores between ticks."""


def tick_until(mission, future, limit_s=3600.0, speed=None):
    """Run the mission's loop (its commands between ticks, as every loop does) until
    ``future`` is done; returns the ticks it took. ``speed``: None, the twin as fast as it
    runs (the plan at the loop's priority), or paced (the plan below it). ``limit_s`` of
    simulated time is a generous bound: on a machine whose cores are all taken, a planning
    process below the loop's priority can wait minutes for one."""
    loop = MissionLoop(mission, pacing=Pacing(speed) if speed else None, ending=CONSOLE)
    ticks = []
    loop.between_ticks.append(lambda: future.done() and loop.stop("planned"))
    loop.after_tick.append(lambda: ticks.append(mission.clock.now()))
    loop.run(limit_s)
    assert future.done(), "the plan never came back"
    return len(ticks)


def test_the_loop_ticks_while_a_plan_runs_and_the_route_arrives_between_ticks(twin_mission):
    mission = surveyed(twin_mission)
    params = mission.config.planner.model_copy(update={"nodes": 5000})
    future = mission.commands.plan_later(2, (0.30, 0.60), params=params)
    assert mission.snapshot().slots[2].state == RobotState.IDLE  # nothing installed yet
    ticks = tick_until(mission, future)
    result = future.result()
    assert result.solved and result.nodes == 5000 and len(result.route) > 2
    assert ticks >= 20, "the loop went on ticking while the plan ran"
    slot = mission.snapshot().slots[2]
    assert slot.state == RobotState.ROUTED and slot.plan is result
    mission.commands.start(2)


def test_while_a_robot_is_planned_it_cannot_start_or_be_planned_again(twin_mission):
    mission = surveyed(twin_mission)
    mission.commands.plan(2, (0.80, 0.60))  # routed
    params = mission.config.planner.model_copy(update=BIG)
    future = mission.commands.plan_later(2, (0.30, 0.60), params=params)
    with pytest.raises(CommandRefused, match="robot 2: its route is still being planned"):
        mission.commands.start(2)
    with pytest.raises(CommandRefused, match="robot 2: its route is still being planned"):
        mission.commands.plan_later(2, (0.30, 0.60))
    for _ in range(10):
        mission.commands.run_pending()
        mission.tick()
    mission.commands.cancel_plan(2)
    ticks = tick_until(mission, future, speed=PACED)
    with pytest.raises(CommandRefused, match="robot 2: the plan was cancelled"):
        future.result()
    assert ticks < 1200, "the plan's process ended at once, not at the end of its search"
    assert mission.snapshot().slots[2].state == RobotState.ROUTED  # the first route stays
    assert mission.snapshot().slots[2].goal_m.tolist() == [0.80, 0.60]
    with pytest.raises(CommandRefused, match="robot 2: no plan is running for it"):
        mission.commands.cancel_plan(2)
    mission.commands.start(2)


def test_a_robot_driven_by_hand_meanwhile_keeps_its_drive(twin_mission):
    mission = surveyed(twin_mission)
    params = mission.config.planner.model_copy(update={"nodes": 5000})
    future = mission.commands.plan_later(2, (0.30, 0.60), params=params)
    mission.commands.drive(2, 0.02, 0.0)
    tick_until(mission, future)
    with pytest.raises(CommandRefused, match="robot 2 is manual: stop it before planning a new route"):
        future.result()
    assert mission.snapshot().slots[2].plan is None


def test_a_failed_plan_is_refused_with_its_reason(twin_mission):
    mission = surveyed(twin_mission)
    future = mission.commands.plan_later(1, (0.60, 0.40))  # inside an obstacle
    tick_until(mission, future)
    with pytest.raises(CommandRefused, match=r"robot 1: goal \(0\.600, 0\.400\) m is inside an obstacle"):
        future.result()


def test_plan_all_beside_the_loop_routes_every_robot_with_a_goal(twin_mission):
    mission = surveyed(twin_mission)
    future = mission.commands.plan_all_later()
    tick_until(mission, future)
    plan = future.result()
    assert sorted(plan.results) == [1, 2, 3, 4]
    assert all(s.state == RobotState.ROUTED for s in mission.snapshot().slots.values())
    assert mission.commands.start_all() == [1, 2, 3, 4]


def test_closing_the_mission_cancels_a_running_plan(twin_mission):
    mission = surveyed(twin_mission)
    params = mission.config.planner.model_copy(update=BIG)
    future = mission.commands.plan_later(2, (0.30, 0.60), params=params)
    mission.close()
    with pytest.raises(CommandRefused):
        future.result(timeout=30)


def niceness(progress=None) -> int:
    """A planning process's work that answers its own niceness."""
    return os.nice(0)


def test_a_plan_runs_below_the_loop_only_while_the_loop_keeps_the_wall_s_time(twin_mission):
    """Paced (the console's twin) or on a table, the robots' commands come first; beside a twin
    ticking as fast as it can, the plan is what the operator waits for."""
    mission = surveyed(twin_mission)
    ours = os.nice(0)
    for pacing, simulated, below in ((Pacing(PACED), True, True), (None, True, False), (None, False, True)):
        mission.clock.simulated = simulated
        loop = MissionLoop(mission, pacing=pacing, ending=CONSOLE)
        assert loop.keeps_wall_time() is below
        job = mission.commands.jobs.start((2,), niceness, (), install=lambda _: None)
        deadline = time.monotonic() + 120  # a safety net: the answer is an event
        while not job.future.done() and time.monotonic() < deadline:
            mission.commands.run_pending()
            time.sleep(0.005)
        assert job.future.result() == (min(19, ours + NICENESS) if below else ours)
