"""Plan one robot's route on the occupancy map: RRT* or Informed RRT*, then post-processing."""

from __future__ import annotations

import math
import time

import numpy as np

from stack.config.schema import PlannerConfig
from stack.metrics.run_metrics import path_length
from stack.perception.occupancy import OccupancyMap
from stack.planning import tree as core
from stack.planning.collision import jump_grid, route_is_valid, segment_free
from stack.planning.postprocess import shortcut, smooth
from stack.planning.result import PlanningError, PlanResult

CHUNK = 32
"""Iterations per call into the compiled core; time limits are checked between calls."""

PROBE_GUARDS = 2.0
"""Spacing of the probe that refuses most blocked edges early, in guard bands (see probe_blocked)."""


def gamma_rrtstar(free_area_m2: float) -> float:
    """A radius constant above Karaman and Frazzoli's bound for the plane:
    gamma > 2 (1 + 1/d)^(1/d) (area / unit-disc area)^(1/d) with d = 2."""
    return 1.1 * 2.0 * math.sqrt(1.5) * math.sqrt(free_area_m2 / math.pi)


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
) -> PlanResult:
    """Plan from ``start_m`` to ``goal_m``; unreachable goals and spent budgets return solved=False."""
    start = np.asarray(start_m, dtype=float).reshape(2)
    goal = np.asarray(goal_m, dtype=float).reshape(2)
    check_endpoint(occupancy, "start", start)
    check_endpoint(occupancy, "goal", goal)
    rng = np.random.default_rng(seed)
    started = time.perf_counter()
    grid, res = jump_grid(occupancy), occupancy.resolution_m

    if segment_free(start[0], start[1], goal[0], goal[1], grid, res):
        route = np.array([start, goal])
        cost = path_length(route)
        elapsed = time.perf_counter() - started
        return PlanResult(
            solved=True,
            route=route,
            cost=cost,
            raw_cost=cost,
            iterations=0,
            nodes=1,
            time_s=elapsed,
            first_solution_s=elapsed,
            goal_distance_m=0.0,
            planner=params.planner,
            tree_nodes=start.reshape(1, 2),
            tree_parents=np.array([-1]),
        )

    tree = core.Tree(params.nodes, occupancy.width_m, occupancy.height_m, params.epsilon_m)
    core.add_root(
        tree.nodes,
        tree.parent,
        tree.cost,
        tree.bucket_head,
        tree.bucket_next,
        tree.state,
        start[0],
        start[1],
        params.epsilon_m,
        tree.bx,
        tree.by,
    )
    vector = np.zeros(14)
    vector[core.P_EPS] = params.epsilon_m
    vector[core.P_RADIUS] = params.radius_m
    if params.shrinking_radius:
        vector[core.P_GAMMA] = gamma_rrtstar(float(occupancy.free.sum()) * res * res)
    vector[core.P_BIAS] = params.goal_bias
    vector[core.P_BUCKET] = params.epsilon_m
    vector[core.P_GX], vector[core.P_GY] = goal
    vector[core.P_SX], vector[core.P_SY] = start
    vector[core.P_W], vector[core.P_H] = occupancy.width_m, occupancy.height_m
    vector[core.P_RES], vector[core.P_GUARD] = res, occupancy.guard_m
    vector[core.P_PROBE] = max(PROBE_GUARDS * occupancy.guard_m, 2 * res)
    max_iterations = params.max_iterations or 50 * params.nodes
    informed = params.planner == "informed"
    first_solution_s: float | None = None

    while tree.size < params.nodes and tree.state[core.N_ITER] < max_iterations:
        core.grow(
            tree.nodes,
            tree.parent,
            tree.cost,
            tree.first_child,
            tree.next_sibling,
            tree.bucket_head,
            tree.bucket_next,
            tree.goal_nodes,
            tree.state,
            tree.scratch,
            tree.scratch_cost,
            tree.stack,
            tree.near_d,
            rng.random((CHUNK, 3)),
            vector,
            grid,
            tree.bx,
            tree.by,
            params.nodes,
            informed,
            params.shrinking_radius,
        )
        now = time.perf_counter() - started
        if first_solution_s is None and tree.state[core.N_GOAL] > 0:
            first_solution_s = now
        if params.time_limit_s is not None and now >= params.time_limit_s:
            break

    n = tree.size
    best_cost, best_node = core.best_goal(
        tree.nodes, tree.cost, tree.goal_nodes, tree.state, goal[0], goal[1]
    )
    solved = best_node >= 0
    if solved:
        branch_end = best_node
        goal_distance = 0.0
    else:
        branch_end = int(np.argmin(np.linalg.norm(tree.nodes[:n] - goal, axis=1)))
        goal_distance = float(np.linalg.norm(tree.nodes[branch_end] - goal))
    route = _branch(tree, branch_end)
    if solved:
        route = np.vstack([route, goal])
    raw_cost = path_length(route)
    if solved and params.shortcut:
        route = shortcut(route, occupancy, rng)
    if solved and params.smooth:
        route = smooth(route, occupancy)
    if not route_is_valid(occupancy, route):
        raise AssertionError("planned route fails the exact guard-band check: a bug in the planner")
    return PlanResult(
        solved=solved,
        route=route,
        cost=path_length(route),
        raw_cost=raw_cost,
        iterations=int(tree.state[core.N_ITER]),
        nodes=n,
        time_s=time.perf_counter() - started,
        first_solution_s=first_solution_s,
        goal_distance_m=goal_distance,
        planner=params.planner,
        tree_nodes=tree.nodes[:n].copy(),
        tree_parents=tree.parent[:n].copy(),
    )


def _branch(tree: core.Tree, node: int) -> np.ndarray:
    out = []
    while node >= 0:
        out.append(tree.nodes[node])
        node = int(tree.parent[node])
    return np.array(out[::-1])
