"""The contract of a planner in the registry: a tree search from start to goal.

An entry is a function ``(occupancy, grid, start, goal, params, rng, progress)
-> SearchOutcome``: ``grid`` is the map's jump grid for edge checks
(:func:`stack.planning.collision.jump_grid`), ``rng`` a seeded Generator,
``params.time_limit_s`` (when set) bounds the search's own time, and
``progress`` (when given) is called now and then with the tree so far (an
operator watching it grow). Endpoint
checks, the straight-line case, post-processing and the final validity check
are :func:`stack.planning.planner.plan_route`'s, the same for every entry.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

if TYPE_CHECKING:
    import numpy as np

    from stack.config.schema import PlannerConfig
    from stack.occupancy import OccupancyMap


@dataclass(frozen=True, kw_only=True)
class SearchOutcome:
    solved: bool
    """The route reaches the goal itself; when False it is the branch that came closest."""
    route: np.ndarray
    """(K, 2) tree branch from the start [m], ending at the goal when solved."""
    iterations: int
    nodes: int
    first_solution_s: float | None
    """When a route to the goal was first known, from the search's start [s]."""
    goal_distance_m: float
    tree_nodes: np.ndarray
    tree_parents: np.ndarray
    watched_s: float = 0.0
    """Time spent showing the tree to ``progress``, not planning [s]."""


@dataclass(frozen=True, kw_only=True)
class SearchProgress:
    """The tree while it grows. The arrays are views into the planner's own: copy what you keep."""

    iterations: int
    nodes: int
    max_nodes: int
    tree_nodes: np.ndarray
    """(nodes, 2) [m]."""
    tree_parents: np.ndarray
    solved: bool
    elapsed_s: float


ProgressCallback = Callable[[SearchProgress], None]


class TreeSearch(Protocol):
    def __call__(
        self,
        occupancy: OccupancyMap,
        grid: np.ndarray,
        start: np.ndarray,
        goal: np.ndarray,
        params: PlannerConfig,
        rng: np.random.Generator,
        progress: ProgressCallback | None = None,
    ) -> SearchOutcome: ...
