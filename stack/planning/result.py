"""What a planner returns, and the error for a start or goal that cannot be planned from."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


class PlanningError(ValueError):
    """A start or goal off the table or inside the guard band; the message says which and by how much."""


@dataclass(frozen=True, kw_only=True)
class PlanResult:
    solved: bool
    """A route reaches the goal itself. When False, ``route`` is the branch that got closest."""
    route: np.ndarray
    """(K, 2) waypoints from the start [m]."""
    cost: float
    """Length of ``route`` [m]."""
    raw_cost: float
    """Length of the route as the tree gave it, before shortcutting and smoothing [m]."""
    iterations: int
    nodes: int
    time_s: float
    first_solution_s: float | None
    """When a route to the goal was first known (None if never) [s]."""
    goal_distance_m: float
    """Distance from the route's last tree node to the goal (the reference GUI's "final node") [m]."""
    planner: str
    tree_nodes: np.ndarray
    """(n, 2) node positions, for drawing."""
    tree_parents: np.ndarray
    """(n,) parent index of each node, -1 for the root."""

    @classmethod
    def straight(
        cls, start: np.ndarray, goal: np.ndarray, *, planner: str, time_s: float = 0.0
    ) -> PlanResult:
        """The straight line from start to goal as the route, no tree grown: where the line is
        free (a planner's first look), or for a controller that finds its own way (planner
        "direct")."""
        route = np.array([start, goal], dtype=float)
        cost = float(np.hypot(*(route[1] - route[0])))
        return cls(
            solved=True,
            route=route,
            cost=cost,
            raw_cost=cost,
            iterations=0,
            nodes=1,
            time_s=time_s,
            first_solution_s=time_s,
            goal_distance_m=0.0,
            planner=planner,
            tree_nodes=route[:1].copy(),
            tree_parents=np.array([-1]),
        )

    def as_json(self) -> dict:
        return {
            "solved": self.solved,
            "path": np.round(self.route, 6).tolist(),
            "cost": round(self.cost, 6),
            "raw_cost": round(self.raw_cost, 6),
            "iterations": self.iterations,
            "nodes": self.nodes,
            "time_s": round(self.time_s, 6),
            "first_solution_s": None if self.first_solution_s is None else round(self.first_solution_s, 6),
            "goal_distance_m": round(self.goal_distance_m, 6),
            "planner": self.planner,
        }
