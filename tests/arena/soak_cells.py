"""Soak cell kinds for the tests, in place of the soak's (their figures are its): an episode in
which every robot drives home safely, at once (:data:`QUICK_SOAK`), or once a Ray actor lets
it go (:data:`HELD_SOAK`, :mod:`tests.arena.soak_cluster`); and one that fails on odd seeds
(:data:`ODD_SEEDS_FAIL`)."""

from __future__ import annotations

from typing import Any

from arena.sweep.cells.base import CellInput, CellKind
from arena.sweep.cells.soak import FIGURES

EPISODES_ACTOR = "soak-episodes"
WAIT_S = 120.0
"""The longest a held episode waits to be let go, on a loaded machine."""


def home(cell: CellInput) -> dict[str, Any]:
    """The figures of an episode in which every robot drove home, touched nothing, and was at
    rest at the end; its simulated length is its seed, so rows tell their seeds apart."""
    figures: dict[str, Any] = {
        f.name: (0 if f.kind is int else 0.0 if f.kind is float else False) for f in FIGURES
    }
    robots = len(cell.config.scenario.robots)
    figures.update(ended_by="finished", robots=robots, robots_reached=robots, reached=True)
    figures.update(stopped_at_end=True, robots_moved=robots, battery_low_pct=90.0)
    figures.update(worst_stop_s=None, stop_budget_s=1.0, sim_duration_s=float(cell.seed))
    return figures


def held(cell: CellInput) -> dict[str, Any]:
    """Tell the episodes' actor this seed started on this node, wait to be let go, go home."""
    import ray

    episodes = ray.get_actor(EPISODES_ACTOR)
    ray.get(episodes.started.remote(cell.seed, ray.get_runtime_context().get_node_id()))
    ray.get(episodes.held.remote(), timeout=WAIT_S)
    return home(cell)


def odd_seeds_fail(cell: CellInput) -> dict[str, Any]:
    if cell.seed % 2:
        raise RuntimeError(f"seed {cell.seed} failed")
    return home(cell)


QUICK_SOAK = CellKind("soak", FIGURES, home)
HELD_SOAK = CellKind("soak", FIGURES, held)
ODD_SEEDS_FAIL = CellKind("soak", FIGURES, odd_seeds_fail)
