"""A mission wired to the twin: the one way tests, benchmarks and experiments build one."""

from __future__ import annotations

from arena.wiring import MissionOptions, mission_on
from stack.config.schema import ArenaConfig
from stack.control.base import Steering
from stack.runtime.backend import BackendOptions
from stack.runtime.mission import Mission
from twin.backend import TwinBackend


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
    twin = TwinBackend(config, seed=seed)
    options = MissionOptions(
        backend_options=BackendOptions(seed=seed),
        feedback=feedback,
        controller=controller,
        safety=safety,
        planner_workers=planner_workers,
    )
    return twin, mission_on(twin.as_backend(), config, options)
