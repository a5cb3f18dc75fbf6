"""A run on the twin for a caller that reads the twin's ground truth: tests, benchmarks and
experiments. The run is opened as every run is (:func:`run.opening.open_run`)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from run.opening import open_run
from run.spec import RunSpec

if TYPE_CHECKING:
    from stack.config.schema import ArenaConfig
    from stack.control.base import Steering
    from stack.runtime.mission import Mission
    from twin.backend import TwinBackend


def twin_of(run_backend: object) -> TwinBackend:
    """The twin behind an open twin backend (its :attr:`~stack.runtime.backend.Backend.engine`)."""
    from twin.backend import TwinBackend

    engine = getattr(run_backend, "engine", None)
    if not isinstance(engine, TwinBackend):
        raise TypeError(f"not a twin backend: {getattr(run_backend, 'name', run_backend)!r}")
    return engine


def twin_mission(
    config: ArenaConfig,
    *,
    feedback: str = "camera",
    seed: int = 0,
    controller: str | Steering | None = None,
    safety: str | None = None,
    planner_workers: int | None = None,
) -> tuple[TwinBackend, Mission]:
    """``feedback``: "camera" (the stack sees only frames) or "truth" (the twin's poses).
    Returns the twin itself too, for callers that read its ground truth."""
    run = open_run(
        RunSpec(
            config=config,
            feedback=feedback,
            seed=seed,
            controller=controller,
            safety=safety,
            planner_workers=planner_workers,
        )
    )
    return twin_of(run.backend), run.mission
