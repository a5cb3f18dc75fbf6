"""What a console is started with (``arena console``'s options): the scenario, the backend,
the twin's speed, the frames sent to the pages, where runs go, what drives."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from stack.runtime.backend import BackendOptions


@dataclass(frozen=True, kw_only=True)
class ConsoleOptions:
    scenario: str
    profile: str | None = None
    """Laid over every scenario the console opens (``--profile``)."""
    backend: str = "twin"
    backend_options: BackendOptions = field(default_factory=BackendOptions)
    speed: float | None = 1.0
    """Twin: simulated seconds per wall second; None runs as fast as the loop can."""
    frame_hz: float = 15.0
    """Camera frames (and state messages) sent to the browsers per wall second."""
    jpeg_quality: int = 70
    frame_width_px: int = 960
    """Frames are scaled to this width for the browser."""
    out_root: Path = Path("runs")
    battery_every_s: float = 10.0
    """Ask every robot for its battery this often (wall time), as the reference's GUI showed it."""
    controller: str | None = None
    """The controller every mission drives with (``--controller``); None: the config's."""
    safety: str | None = None
    """The safety filter (``--safety``); None: the config's."""
