"""Where cells run, keyed by name: ``local`` (a process pool on this machine) or ``ray`` (Ray
tasks, on a local Ray or a cluster). Both take the same tasks and give the same rows."""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from typing import Any, Protocol

from arena.sweep.worker import CellTask
from stack.registry import Registry


class Executor(Protocol):
    workers: int
    """Cells that run at once."""
    where: str
    """Where they run, as the commands say it ("a local pool of 2 workers", "Ray at ...")."""

    def results(self, tasks: Iterable[CellTask]) -> Iterator[dict[str, Any]]:
        """Each task's row, in the order they finish. Keeps about two cells per worker queued,
        so that stopping early leaves little work sent and not done."""
        ...

    def close(self) -> None:
        """Stop every worker now (cells still running are abandoned)."""
        ...


class ExecutorFactory(Protocol):
    def __call__(self, cell: str, workers: int | None, address: str | None) -> Executor:
        """``cell``: the kind of cell (loaded before workers start); ``workers``: cells at
        once (None: every core); ``address``: a cluster's, for the executors that have one."""
        ...


EXECUTORS: Registry[ExecutorFactory] = Registry(
    "executor",
    {
        "local": "arena.sweep.local_pool:LocalPool",
        "ray": "arena.sweep.ray_pool:RayPool",
    },
)
