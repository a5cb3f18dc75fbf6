"""A plain RRT (no rewiring): the smallest tree search the planner registry takes.

Registered as ``"plain_rrt": Entry("plain_rrt:plain_rrt", settings="PlainRRTSettings")`` it
is ``planner.planner = "plain_rrt"`` in a config and ``arena plan --planner plain_rrt``; its
own settings are the config's ``[planner.plain_rrt]`` table, checked against
:class:`PlainRRTSettings`. The endpoint checks, post-processing and the final validity check
are ``plan_route``'s, as for every planner.
"""

from __future__ import annotations

import time
from typing import Annotated

import numpy as np
from pydantic import Field

from stack.config.schema import PlannerConfig, PluginSettings
from stack.occupancy import OccupancyMap
from stack.planning.collision import segment_free
from stack.planning.search import ProgressCallback, SearchOutcome


class PlainRRTSettings(PluginSettings):
    goal_reach_m: Annotated[float, Field(gt=0, le=2)] = 0.10
    """A new node this close to the goal is joined to it, where the edge is free [m]."""


def plain_rrt(
    occupancy: OccupancyMap,
    grid: np.ndarray,
    start: np.ndarray,
    goal: np.ndarray,
    params: PlannerConfig,
    rng: np.random.Generator,
    progress: ProgressCallback | None = None,
) -> SearchOutcome:
    started = time.perf_counter()
    own = params.settings(PlainRRTSettings, params.planner)
    res = occupancy.resolution_m
    size = np.array([occupancy.width_m, occupancy.height_m])
    nodes = np.empty((params.nodes, 2))
    parents = np.full(params.nodes, -1)
    nodes[0], count = start, 1
    iterations, goal_node, first_solution_s = 0, -1, None
    budget = params.max_iterations or 50 * params.nodes
    while count < params.nodes and iterations < budget and goal_node < 0:
        if params.time_limit_s is not None and time.perf_counter() - started > params.time_limit_s:
            break
        iterations += 1
        sample = goal if rng.random() < params.goal_bias else rng.random(2) * size
        near = int(np.argmin(((nodes[:count] - sample) ** 2).sum(axis=1)))
        step = sample - nodes[near]
        length = float(np.hypot(*step))
        new = sample if length <= params.epsilon_m else nodes[near] + step * (params.epsilon_m / length)
        if not segment_free(*nodes[near], *new, grid, res):
            continue
        nodes[count], parents[count] = new, near
        count += 1
        if np.hypot(*(new - goal)) <= own.goal_reach_m and segment_free(*new, *goal, grid, res):
            nodes[count], parents[count] = goal, count - 1
            goal_node, count = count, count + 1
            first_solution_s = time.perf_counter() - started
    distances = np.hypot(*(nodes[:count] - goal).T)
    end = goal_node if goal_node >= 0 else int(np.argmin(distances))
    branch = [end]
    while parents[branch[-1]] >= 0:
        branch.append(int(parents[branch[-1]]))
    return SearchOutcome(
        solved=goal_node >= 0,
        route=nodes[branch[::-1]].copy(),
        iterations=iterations,
        nodes=count,
        first_solution_s=first_solution_s,
        goal_distance_m=float(distances[end]),
        tree_nodes=nodes[:count].copy(),
        tree_parents=parents[:count].copy(),
    )
