"""A mission wired to the twin: the backend's camera, radio and clock, truth on request."""

from __future__ import annotations

from collections.abc import Callable

from stack.config.schema import ArenaConfig
from stack.runtime.mission import Mission
from twin.backend import TwinBackend


def twin_mission(
    config: ArenaConfig,
    *,
    feedback: str = "camera",
    seed: int = 0,
    controller: str | None = None,
    on_tick: Callable | None = None,
) -> tuple[TwinBackend, Mission]:
    """``feedback``: "camera" (the stack sees only frames) or "truth" (the twin's poses)."""
    if feedback not in ("camera", "truth"):
        raise ValueError(f"feedback must be 'camera' or 'truth', got {feedback!r}")
    backend = TwinBackend(config, seed=seed)
    mission = Mission(
        config,
        backend.camera,
        backend.radio,
        backend.clock,
        controller=controller,
        truth=backend.truth if feedback == "truth" else None,
        seed=seed,
        on_tick=on_tick,
    )
    return backend, mission
