"""Cells as Ray tasks: on a Ray started here (this machine's cores, or ``workers`` of them)
or on the cluster at an address (:func:`arena.sweep.ray_connection.connect_ray`).

Every node needs the same microbot-arena installed: a task on other code
refuses its cell (the row says which versions met). Ray is the optional
``cluster`` extra.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable, Iterator
from typing import Any

from arena.sweep.ray_connection import connect_ray
from arena.sweep.worker import CellTask, failed_row, run_cell


class RayPool:
    def __init__(self, cell: str, workers: int | None = None, address: str | None = None) -> None:
        self._connection = connect_ray(address, workers)
        self._ray = ray = self._connection.ray
        self.workers = self._connection.workers
        self.where = self._connection.where()
        # A task whose worker process dies is run once more before its row says so.
        self._remote = ray.remote(num_cpus=1, max_retries=1)(run_cell)
        self._in_flight: dict[Any, CellTask] = {}

    def results(self, tasks: Iterable[CellTask]) -> Iterator[dict[str, Any]]:
        ray = self._ray
        queue = deque(tasks)
        in_flight = self._in_flight
        while queue or in_flight:
            while queue and len(in_flight) < 2 * self.workers:
                task = queue.popleft()
                in_flight[self._remote.remote(task)] = task
            done, _ = ray.wait(list(in_flight), num_returns=1)
            for ref in done:
                task = in_flight.pop(ref)
                try:
                    yield ray.get(ref)
                except ray.exceptions.RayError as exc:
                    yield failed_row(task, f"the Ray task failed: {type(exc).__name__}: {exc}")

    def close(self) -> None:
        for ref in list(self._in_flight):
            self._ray.cancel(ref, force=True)
        self._in_flight.clear()
        self._connection.close()
