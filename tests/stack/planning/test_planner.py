"""RRT* and Informed RRT* against the exact shortest route, seeds, and failure cases."""

from __future__ import annotations

import numpy as np
import pytest

from stack.config.schema import PlannerConfig
from stack.metrics.run_metrics import path_length
from stack.occupancy import build_map
from stack.planning import planner as planner_module
from stack.planning import rrtstar as rrtstar_module
from stack.planning.collision import route_is_valid
from stack.planning.planner import plan_route
from stack.planning.result import PlanningError
from stack.planning.visibility import shortest_route
from tests.stack.planning.conftest import scenario_map

REFERENCE = PlannerConfig(
    planner="rrtstar", nodes=1500, epsilon_m=0.1, rrtstar={"radius_m": 0.2}, shortcut=False
)
INFORMED = PlannerConfig(
    planner="informed", nodes=3000, epsilon_m=0.1, informed={"radius_m": 0.2}, shortcut=True
)


@pytest.mark.parametrize("name", ["maze", "geometric", "concave_rooms", "four_robots"])
def test_routes_come_close_to_the_exact_shortest_route(name):
    config, occupancy = scenario_map(name)
    robot = config.scenario.robots[0]
    _, optimum = shortest_route(occupancy, np.array(robot.start_xy_m), np.array(robot.goal_xy_m))
    for params, limit in ((REFERENCE, 1.10), (INFORMED, 1.02)):
        ratios = []
        for seed in range(3):
            result = plan_route(occupancy, robot.start_xy_m, robot.goal_xy_m, params, seed=seed)
            assert result.solved
            assert route_is_valid(occupancy, result.route)  # dense check: never in the guard band
            assert np.allclose(result.route[0], robot.start_xy_m) and np.allclose(
                result.route[-1], robot.goal_xy_m
            )
            assert result.cost == pytest.approx(path_length(result.route))
            ratios.append(result.cost / optimum)
        assert max(ratios) <= limit, (params.planner, ratios)
        assert min(ratios) >= 0.99  # the reference is within a cell of the true optimum


def test_the_reference_route_itself_is_valid_on_the_grid(maze):
    config, occupancy = maze
    robot = config.scenario.robots[0]
    route, length = shortest_route(occupancy, np.array(robot.start_xy_m), np.array(robot.goal_xy_m))
    assert route_is_valid(occupancy, route)
    assert 2.0 < length < 2.4


def test_the_same_seed_gives_the_same_route(maze):
    config, occupancy = maze
    robot = config.scenario.robots[0]
    runs = [plan_route(occupancy, robot.start_xy_m, robot.goal_xy_m, INFORMED, seed=s) for s in (4, 4, 5)]
    assert np.array_equal(runs[0].route, runs[1].route)
    assert np.array_equal(runs[0].tree_nodes, runs[1].tree_nodes)
    assert not np.array_equal(runs[0].tree_nodes, runs[2].tree_nodes)


def test_the_probe_spacing_changes_the_speed_never_the_tree(maze, monkeypatch):
    config, occupancy = maze
    robot = config.scenario.robots[0]
    reference = PlannerConfig(
        planner="rrtstar", nodes=1500, epsilon_m=0.1, rrtstar={"radius_m": 0.4}, shortcut=False
    )
    trees = []
    for guards in (0.5, 2.0, 50.0):  # samples far closer, as set, and one per edge
        monkeypatch.setattr(rrtstar_module, "PROBE_GUARDS", guards)
        trees.append(plan_route(occupancy, robot.start_xy_m, robot.goal_xy_m, reference, seed=3))
    for other in trees[1:]:
        assert np.array_equal(trees[0].tree_nodes, other.tree_nodes)
        assert np.array_equal(trees[0].tree_parents, other.tree_parents)
        assert np.array_equal(trees[0].route, other.route)


def test_post_processing_never_lengthens_and_smoothing_stays_clear(maze):
    config, occupancy = maze
    robot = config.scenario.robots[0]
    smooth = INFORMED.model_copy(update={"smooth": True})
    result = plan_route(occupancy, robot.start_xy_m, robot.goal_xy_m, smooth, seed=2)
    assert result.cost <= result.raw_cost
    assert route_is_valid(occupancy, result.route)


def test_the_shrinking_radius_variant_solves_too(rooms):
    config, occupancy = rooms
    robot = config.scenario.robots[0]
    params = REFERENCE.model_copy(update={"rrtstar": {"radius_m": 0.2, "shrinking_radius": True}})
    result = plan_route(occupancy, robot.start_xy_m, robot.goal_xy_m, params, seed=0)
    assert result.solved and route_is_valid(occupancy, result.route)


def test_a_free_straight_line_is_the_route():
    occupancy = build_map([], width_m=1.2, height_m=0.8, resolution_m=0.002, guard_m=0.04)
    result = plan_route(occupancy, (0.2, 0.2), (1.0, 0.6), INFORMED)
    assert result.solved and len(result.route) == 2 and result.iterations == 0
    assert result.cost == pytest.approx(np.hypot(0.8, 0.4))


def test_an_unreachable_goal_returns_the_closest_branch():
    box = [np.array([[0.8, 0.2], [1.1, 0.2], [1.1, 0.6], [0.8, 0.6]])]
    ring = build_map(box, width_m=1.2, height_m=0.8, resolution_m=0.002, guard_m=0.04)
    # carve the goal's room out of the box: a closed room with free space inside
    inside = ring.occupied.copy()
    inside[130:170, 430:520] = False
    occupancy = build_map([], width_m=1.2, height_m=0.8, resolution_m=0.002, guard_m=0.01, occupied=inside)
    result = plan_route(occupancy, (0.2, 0.4), (0.95, 0.3), PlannerConfig(nodes=400), seed=1)
    assert not result.solved
    assert result.goal_distance_m > 0.1
    assert np.allclose(result.route[0], (0.2, 0.4)) and route_is_valid(occupancy, result.route)


def test_an_exhausted_budget_returns_a_partial_branch(maze):
    config, occupancy = maze
    robot = config.scenario.robots[0]
    result = plan_route(occupancy, robot.start_xy_m, robot.goal_xy_m, PlannerConfig(nodes=30), seed=0)
    assert not result.solved and result.nodes == 30
    assert result.goal_distance_m == pytest.approx(np.linalg.norm(result.route[-1] - robot.goal_xy_m))


def test_a_time_limit_stops_the_search():
    config, occupancy = scenario_map("maze")
    robot = config.scenario.robots[0]
    params = PlannerConfig(planner="informed", nodes=200_000, time_limit_s=0.05)
    result = plan_route(occupancy, robot.start_xy_m, robot.goal_xy_m, params, seed=0)
    assert result.nodes < 200_000 and result.time_s < 1.0
    assert result.first_solution_s is None or result.first_solution_s <= result.time_s


@pytest.mark.parametrize(
    "start, goal, message",
    [
        ((1.30, 0.4), (0.5, 0.4), r"start \(1\.300, 0\.400\) m is off the 1\.2 x 0\.8 m table by 0\.100 m"),
        ((0.14, 0.14), (0.30, 0.30), r"goal \(0\.300, 0\.300\) m is inside an obstacle"),
        (
            (0.14, 0.14),
            (0.27, 0.30),
            r"goal \(0\.270, 0\.300\) m is inside the guard band: 0\.0\d\d m from the nearest obstacle "
            r"or table edge, the guard band needs 0\.042 m \(0\.0\d\d m short\)",
        ),
        ((0.02, 0.40), (0.5, 0.4), r"start \(0\.020, 0\.400\) m is inside the guard band"),
    ],
)
def test_bad_starts_and_goals_say_which_and_by_how_much(maze, start, goal, message):
    _, occupancy = maze
    with pytest.raises(PlanningError, match=message):
        plan_route(occupancy, start, goal, INFORMED)


def test_coinciding_waypoints_do_not_both_vanish_when_tidying_a_route():
    from stack.planning.postprocess import _drop_collinear

    corner = [0.65, 0.20]
    route = np.array([[0.60, 0.20], corner, corner, [0.65, 0.30], [0.70, 0.30], [0.80, 0.30]])
    free = np.full((400, 600), 255, np.uint8)
    tidy = _drop_collinear(route, free, 0.002)
    assert tidy.tolist() == [[0.60, 0.20], corner, [0.65, 0.30], [0.80, 0.30]]


GUARD_BAND_EDGE = [  # blocked cells (#) of a guard band's edge, from row 269, column 277, 2 mm cells
    "............#####",
    "........#########",
    ".....############",
    "..###############",
    "#################",
]
"""Where a soak episode's replan was pulled taut along the band (seed 575 of the default faults)."""


def test_a_waypoint_on_the_line_stays_where_the_one_segment_would_cross_a_blocked_cell():
    # two segments that each keep out of the band, through a waypoint on their line (to 1e-9
    # rad); the one segment that would replace them clips a blocked cell's corner
    from stack.planning.collision import segment_free_dense
    from stack.planning.postprocess import _drop_collinear

    res = 0.002
    grid = np.ones((400, 600), np.uint8)
    for k, row in enumerate(GUARD_BAND_EDGE):
        grid[269 + k, 277 : 277 + len(row)] = [0 if c == "#" else 1 for c in row]
    route = np.array([[0.56818926, 0.54054513], [0.57198695, 0.53940182], [0.57578464, 0.53825852]])
    halves = [segment_free_dense(*route[k], *route[k + 1], grid, res) for k in (0, 1)]
    assert halves == [True, True] and not segment_free_dense(*route[0], *route[2], grid, res)
    assert _drop_collinear(route, grid, res).tolist() == route.tolist()


class FakeClock:
    """perf_counter for the planner: a millisecond per reading, plus what a test adds."""

    def __init__(self):
        self.now = 0.0

    def perf_counter(self):
        self.now += 1e-3
        return self.now


def test_a_watcher_sees_the_tree_grow_and_its_watching_is_not_planning_time(maze, monkeypatch):
    config, occupancy = maze
    robot = config.scenario.robots[0]
    params = PlannerConfig(
        planner="rrtstar", nodes=3000, epsilon_m=0.1, rrtstar={"radius_m": 0.4}, shortcut=False
    )
    clock = FakeClock()
    monkeypatch.setattr(rrtstar_module, "time", clock)
    monkeypatch.setattr(planner_module, "time", clock)
    seen = []

    def watch(progress):
        seen.append((progress.nodes, progress.tree_nodes.copy()))
        clock.now += 10.0  # a very slow watcher

    watched = plan_route(occupancy, robot.start_xy_m, robot.goal_xy_m, params, seed=3, progress=watch)
    plain = plan_route(occupancy, robot.start_xy_m, robot.goal_xy_m, params, seed=3)
    assert np.array_equal(watched.route, plain.route)  # watching changes nothing
    sizes = [n for n, _ in seen]
    assert len(seen) >= 2 and sizes == sorted(sizes) and sizes[-1] <= watched.nodes
    assert all(len(nodes) == n for n, nodes in seen)
    assert watched.time_s < 10.0  # the watcher's ten seconds a look are not planning time


def test_a_time_limit_counts_planning_only(maze, monkeypatch):
    config, occupancy = maze
    robot = config.scenario.robots[0]
    clock = FakeClock()
    monkeypatch.setattr(rrtstar_module, "time", clock)
    monkeypatch.setattr(planner_module, "time", clock)
    params = PlannerConfig(planner="informed", nodes=3000, time_limit_s=0.2)
    result = plan_route(occupancy, robot.start_xy_m, robot.goal_xy_m, params, seed=0)
    assert result.iterations == 32 * round(0.2 / 1e-3)  # one clock reading per chunk of 32
