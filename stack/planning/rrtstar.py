"""The two tree searches of the planner registry: RRT* and Informed RRT*.

Both grow the compiled tree of :mod:`stack.planning.tree` (the papers are
cited there) in chunks of iterations, checking the time limit between chunks,
and return the cheapest branch to the goal, or the branch that came closest.
"""

from __future__ import annotations

import math
import time
from functools import partial

import numpy as np

from stack.config.schema import PlannerConfig
from stack.occupancy import OccupancyMap
from stack.planning import tree as core
from stack.planning.rewiring import RewiringSettings
from stack.planning.search import ProgressCallback, SearchOutcome, SearchProgress

CHUNK = 32
"""Iterations per call into the compiled core; time limits are checked between calls."""

PROGRESS_EVERY_S = 0.05
"""How often a watcher (``progress``) is shown the tree [s of planning]."""

PROBE_GUARDS = 2.0
"""Spacing of the probe that refuses most blocked edges early, in guard bands (see probe_blocked)."""


def gamma_rrtstar(free_area_m2: float) -> float:
    """A radius constant above Karaman and Frazzoli's bound for the plane:
    gamma > 2 (1 + 1/d)^(1/d) (area / unit-disc area)^(1/d) with d = 2."""
    return 1.1 * 2.0 * math.sqrt(1.5) * math.sqrt(free_area_m2 / math.pi)


def _grow(
    occupancy: OccupancyMap,
    grid: np.ndarray,
    start: np.ndarray,
    goal: np.ndarray,
    params: PlannerConfig,
    rng: np.random.Generator,
    progress: ProgressCallback | None = None,
    *,
    informed: bool,
) -> SearchOutcome:
    started = time.perf_counter()
    rewiring = params.settings(RewiringSettings, params.planner)
    res = occupancy.resolution_m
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
    vector[core.P_RADIUS] = rewiring.radius_m
    if rewiring.shrinking_radius:
        vector[core.P_GAMMA] = gamma_rrtstar(float(occupancy.free.sum()) * res * res)
    vector[core.P_BIAS] = params.goal_bias
    vector[core.P_BUCKET] = params.epsilon_m
    vector[core.P_GX], vector[core.P_GY] = goal
    vector[core.P_SX], vector[core.P_SY] = start
    vector[core.P_W], vector[core.P_H] = occupancy.width_m, occupancy.height_m
    vector[core.P_RES], vector[core.P_GUARD] = res, occupancy.guard_m
    vector[core.P_PROBE] = max(PROBE_GUARDS * occupancy.guard_m, 2 * res)
    max_iterations = params.max_iterations or 50 * params.nodes
    first_solution_s: float | None = None
    shown_s = 0.0
    watched_s = 0.0
    """Time spent in ``progress``: the operator's watching is not planning time."""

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
            rewiring.shrinking_radius,
        )
        now = time.perf_counter() - started - watched_s
        if first_solution_s is None and tree.state[core.N_GOAL] > 0:
            first_solution_s = now
        if params.time_limit_s is not None and now >= params.time_limit_s:
            break
        if progress is not None and now - shown_s >= PROGRESS_EVERY_S:
            shown_s = now
            before = time.perf_counter()
            size = tree.size
            progress(
                SearchProgress(
                    iterations=int(tree.state[core.N_ITER]),
                    nodes=size,
                    max_nodes=params.nodes,
                    tree_nodes=tree.nodes[:size],
                    tree_parents=tree.parent[:size],
                    solved=bool(tree.state[core.N_GOAL] > 0),
                    elapsed_s=now,
                )
            )
            watched_s += time.perf_counter() - before

    n = tree.size
    _, best_node = core.best_goal(tree.nodes, tree.cost, tree.goal_nodes, tree.state, goal[0], goal[1])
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
    return SearchOutcome(
        solved=solved,
        route=route,
        iterations=int(tree.state[core.N_ITER]),
        nodes=n,
        first_solution_s=first_solution_s,
        goal_distance_m=goal_distance,
        tree_nodes=tree.nodes[:n].copy(),
        tree_parents=tree.parent[:n].copy(),
        watched_s=watched_s,
    )


rrtstar = partial(_grow, informed=False)
"""RRT* as the reference system used it: uniform samples (and a goal bias)."""
informed_rrtstar = partial(_grow, informed=True)
"""Informed RRT*: once a route exists, samples come only from its ellipse."""


def _branch(tree: core.Tree, node: int) -> np.ndarray:
    out = []
    while node >= 0:
        out.append(tree.nodes[node])
        node = int(tree.parent[node])
    return np.array(out[::-1])
