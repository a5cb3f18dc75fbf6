"""Under a filter that moves robots (barriers), routes keep room from the obstacles the filter
lets a robot drive in, and a robot pushed off its way is re-routed from where it stands."""

from __future__ import annotations

import numpy as np
import pytest

from stack.planning.collision import jump_grid, segment_free
from stack.runtime.events import RoutePlanned
from tests.conftest import build_config

FAST = {"pid": {"linear_speed_m_s": 0.04}}
WALL = [{"kind": "rect", "center_m": [0.60, 0.475], "size_m": [0.02, 0.65]}]
"""A wall from y = 0.15 m to the table's far edge: the way past it is the gap below."""


def one_robot(safety: str):
    robots = [{"id": 1, "start_xy_m": [0.30, 0.40], "start_heading_deg": 0.0, "goal_xy_m": [0.90, 0.40]}]
    return build_config("four_robots", robots, WALL, control=FAST, safety={"filter": safety})


def test_under_barriers_routes_keep_the_filter_s_room_from_the_obstacles(twin_mission):
    config = one_robot("barriers")
    _, mission = twin_mission(config)
    mission.survey()
    guard = mission.snapshot().occupancy.guard_m
    assert guard == pytest.approx(config.robot.body_size_m * np.sqrt(0.5) + 0.006)
    _, rules = twin_mission(one_robot("circle_rules"))
    rules.survey()
    assert rules.snapshot().occupancy.guard_m == pytest.approx(guard - 0.006)  # the rules need none


def run_until(mission, done, limit_s: float) -> None:
    start = mission.clock.now()
    while not done() and mission.clock.now() - start < limit_s:
        mission.tick()


def test_a_robot_pushed_off_its_way_is_rerouted_from_where_it_stands(twin_mission):
    twin, mission = twin_mission(one_robot("barriers"))
    planned, standing = [], []
    mission.bus.subscribe(planned.append, RoutePlanned)
    mission.bus.subscribe(lambda e: standing.append(twin.world.poses()[0, :2].copy()), RoutePlanned)
    mission.survey()
    mission.commands.plan_all()
    first = planned[0].result.route
    assert first[1][1] < 0.15  # round the wall's foot
    mission.commands.start_all()
    run_until(mission, lambda: twin.world.poses()[0, 0] > 0.40, 30.0)
    twin.world.nudge(1, 0.35, 0.0)  # past the wall: the way to the waypoint below it cuts the wall's end
    here = twin.world.poses()[0, :2].copy()
    target = mission.snapshot().slots[1].progress.target
    occupancy = mission.snapshot().occupancy
    assert not segment_free(*here, *target, jump_grid(occupancy), occupancy.resolution_m)
    run_until(mission, lambda: len(planned) > 1, 5.0)
    rerouted = planned[-1]
    assert rerouted.replanned and np.hypot(*(rerouted.result.route[0] - standing[-1])) < 0.005
    assert rerouted.t_s - planned[0].t_s >= 1.0  # not before the way had been blocked a second
    report = mission.run(60.0)
    assert report.robots[1].reached and report.robots[1].replans == 1
    assert len(twin.world.contacts) == 0


def test_under_the_circle_rules_nothing_is_rerouted(twin_mission):
    twin, mission = twin_mission(one_robot("circle_rules"))
    assert not mission._parts.replanner.rejoins
    planned = []
    mission.bus.subscribe(planned.append, RoutePlanned)
    mission.survey()
    mission.commands.plan_all()
    mission.commands.start_all()
    run_until(mission, lambda: twin.world.poses()[0, 0] > 0.40, 30.0)
    twin.world.nudge(1, 0.35, 0.0)
    run_until(mission, lambda: False, 3.0)
    assert len(planned) == 1


def test_four_robots_crossing_under_barriers_all_reach_their_goals(twin_mission):
    """Before routes kept the filter's room, two of them stood against an obstacle for good."""
    twin, mission = twin_mission(build_config("four_robots", control=FAST, safety={"filter": "barriers"}))
    mission.survey()
    mission.commands.plan_all()
    mission.commands.start_all()
    report = mission.run(240.0)
    assert [r.reached for r in report.robots.values()] == [True] * 4
    assert len(twin.world.contacts) == 0


def test_a_robot_pushed_past_its_target_takes_the_next_waypoint(twin_mission):
    """The inverse-kinematics controller follows 2 cm sub-segments: a robot the filter carries
    past its target (circling round a crowd) would turn back for it, and in the swap none got
    home. Under the barriers it takes the next waypoint instead, one a tick, while its way
    there is free; under the circle rules (which move no one) a target is taken when reached."""
    robots = [{"id": 1, "start_xy_m": [0.30, 0.40], "start_heading_deg": 0.0, "goal_xy_m": [0.90, 0.40]}]
    behind, taken = {}, {}
    for safety in ("barriers", "circle_rules"):
        config = build_config("four_robots", robots, [], safety={"filter": safety})
        twin, mission = twin_mission(config, controller="ik")
        mission.survey()
        mission.commands.plan_all()
        mission.commands.start_all()
        run_until(mission, lambda twin=twin: twin.world.poses()[0, 0] > 0.40, 30.0)
        progress = mission.snapshot().slots[1].progress
        before = progress.index
        twin.world.nudge(1, 0.10, 0.0)  # 10 cm on along its route, five sub-segments
        run_until(mission, lambda: False, 0.3)
        point = mission._parts.controller.control_point(twin.world.poses())[0]
        behind[safety] = float(point[0] - progress.target[0])
        taken[safety] = progress.index - before
    assert -0.03 < behind["barriers"] < 0.0 and taken["barriers"] >= 5  # the waypoint just ahead
    assert behind["circle_rules"] > 0.0 and taken["circle_rules"] == 0  # it turns back for it


def test_a_robot_pushed_past_its_target_keeps_it_where_the_way_on_cuts_an_obstacle(twin_mission):
    twin, mission = twin_mission(one_robot("barriers"))
    mission.survey()
    mission.commands.plan_all()
    mission.commands.start_all()
    run_until(mission, lambda: twin.world.poses()[0, 0] > 0.40, 30.0)
    progress = mission.snapshot().slots[1].progress
    target, after = progress.target.copy(), np.array(progress.target_and_next[1])
    x, y = twin.world.poses()[0, :2]
    twin.world.nudge(1, 0.70 - x, 0.16 - y)  # past the wall: nearer the waypoint after its foot
    point = mission._parts.controller.control_point(twin.world.poses())[0]
    assert np.hypot(*(after - point)) < np.hypot(*(target - point))
    run_until(mission, lambda: False, 0.5)  # before the re-route (after a second)
    np.testing.assert_array_equal(progress.target, target)
