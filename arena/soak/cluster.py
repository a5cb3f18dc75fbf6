"""A soak's episodes as Ray tasks across a cluster's nodes: one task an episode, a core each,
spread over the nodes (Ray's "SPREAD" scheduling), rows back as they finish.

A node that dies takes its running episodes with it; Ray runs each of them again on a node
that lives (a task's retries are for failures of the system, a dead worker or node, not for
an episode's own error, which is its row's). An episode whose every try was lost comes back
as a row with the error, and a resumed soak runs it again. Nothing is counted twice: a task
gives one row however often it ran, and the soak's record keeps one row a seed.

The task runs the soak's cell kind as the driver has it registered (a test's replacement,
say), and its row names the node it ran on. Every node needs the same microbot-arena
installed: a task on other code refuses its episode (the row says which versions met).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable, Iterator
from typing import Any

from arena.sweep.cells.registry import CELL_KINDS
from arena.sweep.ray_connection import connect_ray
from arena.sweep.worker import CellTask, failed_row

TRIES = 4
"""How many times an episode may be started: once, and again after each of three lost tries."""


def run_on_node(cell: str, entry: str, task: CellTask) -> dict[str, Any]:
    """A Ray task: the episode's row, its ``worker`` the node's id and the process's."""
    import os

    import ray

    from arena.sweep.worker import run_cell

    CELL_KINDS.add(cell, entry, replace=True)
    row = run_cell(task)
    row["worker"] = f"node {ray.get_runtime_context().get_node_id()[:12]}:{os.getpid()}"
    return row


class SoakCluster:
    """The :class:`arena.sweep.executors.Executor` of ``arena soak --ray``."""

    def __init__(self, cell: str, workers: int | None = None, address: str | None = None) -> None:
        self._connection = connect_ray(address, workers)
        self._ray = ray = self._connection.ray
        self.workers = self._connection.workers
        self.nodes = self._connection.nodes
        self.where = self._connection.where()
        self._cell, self._entry = cell, CELL_KINDS.path(cell)
        self._remote = ray.remote(num_cpus=1, max_retries=TRIES - 1, scheduling_strategy="SPREAD")(
            run_on_node
        )
        self._in_flight: dict[Any, CellTask] = {}

    def results(self, tasks: Iterable[CellTask]) -> Iterator[dict[str, Any]]:
        ray = self._ray
        queue = deque(tasks)
        in_flight = self._in_flight
        while queue or in_flight:
            while queue and len(in_flight) < 2 * self.workers:
                task = queue.popleft()
                in_flight[self._remote.remote(self._cell, self._entry, task)] = task
            done, _ = ray.wait(list(in_flight), num_returns=1)
            for ref in done:
                task = in_flight.pop(ref)
                try:
                    yield ray.get(ref)
                except ray.exceptions.RayTaskError as exc:  # raised by the task, not retried
                    yield failed_row(task, f"the episode's task failed: {exc.cause!r}")
                except ray.exceptions.RayError as exc:
                    yield failed_row(task, f"lost {TRIES} times on the cluster: {type(exc).__name__}: {exc}")

    def close(self) -> None:
        for ref in list(self._in_flight):
            self._ray.cancel(ref, force=True)
        self._in_flight.clear()
        self._connection.close()
