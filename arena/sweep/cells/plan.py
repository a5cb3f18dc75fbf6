"""A planning cell: one robot's route (the scenario's first robot with a goal) on the table's
map, and how good it is against the exact shortest route.

With ``truth`` feedback the map is built from the scenario's obstacles; with
``camera`` it is surveyed from the twin's rendered frames, as a run would see
it. The other robots are not on the map (the reference planned one robot at a
time on the obstacles alone).
"""

from __future__ import annotations

import functools
import json
from typing import TYPE_CHECKING, Any

from arena.sweep.cells.base import CellInput, CellKind, Figure

if TYPE_CHECKING:
    from stack.config.schema import ArenaConfig, Point
    from stack.occupancy import OccupancyMap

FIGURES = (
    Figure("solved", bool, "a route reaches the goal"),
    Figure("cost_m", float, "route length after post-processing [m]"),
    Figure("optimum_m", float, "exact shortest route on the same map (visibility graph) [m]"),
    Figure("cost_ratio", float, "cost / optimum (empty where the visibility graph has no route)"),
    Figure("iterations", int, "samples drawn"),
    Figure("nodes", int, "tree nodes"),
    Figure("time_s", float, "planning time: tree and post-processing [s]"),
    Figure("first_solution_s", float, "when a route to the goal was first known [s]"),
    Figure("goal_distance_m", float, "the final tree node's distance to the goal [m]"),
)


def prepare() -> None:
    from stack.planning.planner import load_compiled

    load_compiled()


def run(cell: CellInput) -> dict[str, Any]:
    from stack.planning.planner import plan_route

    config = cell.config
    robot = next((r for r in config.scenario.robots if r.goal_xy_m is not None), None)
    if robot is None:
        raise ValueError(f"scenario {config.scenario.name!r} has no robot with a goal to plan for")
    start, goal = robot.start_xy_m, robot.goal_xy_m
    assert goal is not None  # the robot was chosen for having one
    if cell.feedback == "camera":
        occupancy = _camera_map(config, cell.seed)
        optimum = _optimum(occupancy, start, goal)
    else:
        occupancy, optimum = _truth_problem(_problem_key(config, start, goal))
    result = plan_route(occupancy, start, goal, config.planner, seed=cell.seed)
    return {
        "solved": result.solved,
        "cost_m": result.cost,
        "optimum_m": optimum,
        "cost_ratio": result.cost / optimum if optimum and result.solved else None,
        "iterations": result.iterations,
        "nodes": result.nodes,
        "time_s": result.time_s,
        "first_solution_s": result.first_solution_s,
        "goal_distance_m": result.goal_distance_m,
    }


def _problem_key(config: ArenaConfig, start: Point, goal: Point) -> str:
    """What the map and the optimum depend on, as a string (the cache's key: cells of one
    scenario share them, whatever their planner parameters)."""
    from stack.geometry import obstacle_outline
    from stack.occupancy import guard_band_m

    return json.dumps(
        {
            "outlines": [obstacle_outline(o).tolist() for o in config.scenario.obstacles],
            "width_m": config.table.width_m,
            "height_m": config.table.height_m,
            "resolution_m": config.perception.grid_resolution_m,
            "guard_m": guard_band_m(config),
            "start": start,
            "goal": goal,
        }
    )


@functools.lru_cache(maxsize=16)
def _truth_problem(key: str) -> tuple[OccupancyMap, float | None]:
    """The map of the scenario's own obstacles, and the exact shortest route's length on it."""
    import numpy as np

    from stack.occupancy import build_map

    problem = json.loads(key)
    occupancy = build_map(
        [np.array(outline) for outline in problem["outlines"]],
        width_m=problem["width_m"],
        height_m=problem["height_m"],
        resolution_m=problem["resolution_m"],
        guard_m=problem["guard_m"],
    )
    return occupancy, _optimum(occupancy, tuple(problem["start"]), tuple(problem["goal"]))


def _camera_map(config: ArenaConfig, seed: int) -> OccupancyMap:
    """The map a run would plan on: surveyed from the twin's rendered frames."""
    from run.opening import open_run
    from run.spec import RunSpec

    with open_run(RunSpec(config=config, seed=seed)) as run:
        return run.mission.survey().occupancy


def _optimum(occupancy: OccupancyMap, start: Point, goal: Point) -> float | None:
    import numpy as np

    from stack.planning.visibility import shortest_route

    found = shortest_route(occupancy, np.array(start), np.array(goal))
    return None if found is None else found[1]


PLAN = CellKind("plan", FIGURES, run, prepare)
