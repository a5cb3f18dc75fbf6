"""All robots planned in parallel worker processes over one shared map."""

from __future__ import annotations

import numpy as np

from stack.config import load_config
from stack.geometry import obstacle_outline
from stack.occupancy import guard_band_m, robot_radius_m
from stack.planning.fleet import FleetPlanner, RobotTask

CONFIG = load_config("four_robots")
OBSTACLES = [obstacle_outline(o) for o in CONFIG.scenario.obstacles]
TASKS = [RobotTask(r.id, r.start_xy_m, r.goal_xy_m) for r in CONFIG.scenario.robots]


def distance_to_route(point, route):
    a, b = route[:-1], route[1:]
    d = b - a
    t = np.clip(((point - a) * d).sum(axis=1) / (d * d).sum(axis=1), 0, 1)
    return float(np.min(np.linalg.norm(a + t[:, None] * d - point, axis=1)))


def test_every_robot_gets_a_route_around_the_others_and_crossings_are_found():
    with FleetPlanner(CONFIG, workers=2) as planner:
        plan = planner.plan(OBSTACLES, TASKS, seed=3)
    assert plan.errors == {}
    assert set(plan.routes) == {1, 2, 3, 4}
    keep_off = robot_radius_m(CONFIG) + guard_band_m(CONFIG) - 2 * CONFIG.perception.grid_resolution_m
    for task in TASKS:
        for other in TASKS:
            if other.robot_id != task.robot_id:
                assert distance_to_route(np.array(other.start_m), plan.routes[task.robot_id]) > keep_off
    pairs = {(c.robot_a, c.robot_b) for c in plan.crossings}
    assert (1, 2) in pairs and (3, 4) in pairs  # they swap sides: their routes must cross


def test_parallel_and_serial_planning_give_the_same_routes():
    with FleetPlanner(CONFIG, workers=2) as parallel, FleetPlanner(CONFIG, workers=1) as serial:
        a = parallel.plan(OBSTACLES, TASKS, seed=7)
        b = serial.plan(OBSTACLES, TASKS, seed=7)
    for rid in a.routes:
        assert np.array_equal(a.routes[rid], b.routes[rid])


def test_a_robot_standing_on_anothers_goal_is_not_an_obstacle_to_it():
    tasks = [RobotTask(1, (0.15, 0.20), (1.05, 0.60)), RobotTask(4, (1.05, 0.60), (0.25, 0.72))]
    with FleetPlanner(CONFIG, workers=1) as planner:
        plan = planner.plan(OBSTACLES, tasks, seed=0)
    assert plan.errors == {}
    assert set(plan.routes) == {1, 4}


def test_an_unplannable_goal_is_reported_for_that_robot_only():
    tasks = [RobotTask(1, (0.15, 0.20), (0.60, 0.40)), RobotTask(4, (1.05, 0.60), (0.25, 0.72))]
    with FleetPlanner(CONFIG, workers=1) as planner:
        plan = planner.plan(OBSTACLES, tasks, seed=0)
    assert set(plan.errors) == {1}
    assert "goal (0.600, 0.400) m is inside an obstacle" in plan.errors[1]
    assert 4 in plan.routes
