"""Plan one robot's route on the occupancy map: the registry's tree search, then post-processing.

Every planner of :data:`stack.planning.registry.PLANNERS` gets the same
frame: the start and goal are checked against the map (off the table, inside
the guard band: an error that says by how much), a straight free line is
taken as it is, and a solved route is shortcut (and smoothed) and checked
against the exact guard band before it is returned.
"""

from __future__ import annotations

import functools
import time

import numpy as np

from stack.config.schema import PlannerConfig
from stack.metrics.run_metrics import path_length
from stack.occupancy import OccupancyMap
from stack.planning.collision import jump_grid, route_is_valid, segment_free
from stack.planning.postprocess import shortcut, smooth
from stack.planning.registry import PLANNERS
from stack.planning.result import PlanningError, PlanResult
from stack.planning.search import ProgressCallback


@functools.cache
def load_compiled() -> None:
    """Load (or compile) every compiled function of the planners in this process, with a tiny
    plan of each kind, so that no planning time limit pays for it. Once per process; nothing
    to do where the kernels were compiled ahead of time (they are ready when imported)."""
    from stack.compiled import aot_module
    from stack.occupancy import build_map

    if aot_module() is not None:
        return

    wall = [np.array([[0.09, 0.0], [0.11, 0.0], [0.11, 0.1], [0.09, 0.1]])]
    blocked = build_map(wall, width_m=0.2, height_m=0.2, resolution_m=0.005, guard_m=0.02)
    for planner in PLANNERS.names():
        params = PlannerConfig(planner=planner, nodes=300, smooth=True)
        result = _plan(blocked, np.array([0.05, 0.05]), np.array([0.15, 0.05]), params, 0, None)
        assert result.solved, "the warm-up plan goes round the wall (and so through post-processing)"


def check_endpoint(occupancy: OccupancyMap, name: str, xy: np.ndarray) -> None:
    """Refuse a start or goal off the table or inside the guard band, saying by how much."""
    x, y = float(xy[0]), float(xy[1])
    w, h = occupancy.width_m, occupancy.height_m
    outside = max(-x, x - w, -y, y - h, 0.0)
    if outside > 0:
        raise PlanningError(f"{name} ({x:.3f}, {y:.3f}) m is off the {w} x {h} m table by {outside:.3f} m")
    r, c = occupancy.cell_of(np.array([[x, y]]))
    clearance = float(occupancy.clearance_m[r[0], c[0]])
    if clearance < occupancy.guard_m:
        what = "inside an obstacle" if occupancy.occupied[r[0], c[0]] else "inside the guard band"
        short = occupancy.guard_m - clearance
        raise PlanningError(
            f"{name} ({x:.3f}, {y:.3f}) m is {what}: {clearance:.3f} m from the nearest obstacle or "
            f"table edge, the guard band needs {occupancy.guard_m:.3f} m ({short:.3f} m short)"
        )


def plan_route(
    occupancy: OccupancyMap,
    start_m: np.ndarray | tuple[float, float],
    goal_m: np.ndarray | tuple[float, float],
    params: PlannerConfig,
    seed: int = 0,
    progress: ProgressCallback | None = None,
) -> PlanResult:
    """Plan from ``start_m`` to ``goal_m``; unreachable goals and spent budgets return solved=False.
    ``progress`` is shown the tree as it grows (see :mod:`stack.planning.search`). The compiled
    code is loaded first, outside the clock: ``time_s`` and the time limit are planning alone."""
    load_compiled()
    start = np.asarray(start_m, dtype=float).reshape(2)
    goal = np.asarray(goal_m, dtype=float).reshape(2)
    return _plan(occupancy, start, goal, params, seed, progress)


def _plan(
    occupancy: OccupancyMap,
    start: np.ndarray,
    goal: np.ndarray,
    params: PlannerConfig,
    seed: int,
    progress: ProgressCallback | None,
) -> PlanResult:
    check_endpoint(occupancy, "start", start)
    check_endpoint(occupancy, "goal", goal)
    search = PLANNERS.load(params.planner)
    rng = np.random.default_rng(seed)
    started = time.perf_counter()
    grid = jump_grid(occupancy)

    if segment_free(start[0], start[1], goal[0], goal[1], grid, occupancy.resolution_m):
        return PlanResult.straight(start, goal, planner=params.planner, time_s=time.perf_counter() - started)

    outcome = search(occupancy, grid, start, goal, params, rng, progress)
    route = outcome.route
    raw_cost = path_length(route)
    if outcome.solved and params.shortcut:
        route = shortcut(route, occupancy, rng)
    if outcome.solved and params.smooth:
        route = smooth(route, occupancy)
    if not route_is_valid(occupancy, route):
        raise AssertionError("planned route fails the exact guard-band check: a bug in the planner")
    return PlanResult(
        solved=outcome.solved,
        route=route,
        cost=path_length(route),
        raw_cost=raw_cost,
        iterations=outcome.iterations,
        nodes=outcome.nodes,
        time_s=time.perf_counter() - started - outcome.watched_s,
        first_solution_s=outcome.first_solution_s,
        goal_distance_m=outcome.goal_distance_m,
        planner=params.planner,
        tree_nodes=outcome.tree_nodes,
        tree_parents=outcome.tree_parents,
    )
