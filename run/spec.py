"""What a run is, before it is opened: :class:`RunSpec`, the one description every way in
(``arena run``, the console, sweep and soak cells, the lab's check and its jobs) fills in and
hands to :func:`run.opening.open_run`."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from stack.runtime.backend import BackendOptions

if TYPE_CHECKING:
    from stack.config.schema import ArenaConfig
    from stack.control.base import Steering

RERUN_MODES = ("save", "serve", "off")


@dataclass(frozen=True, kw_only=True)
class OutputSpec:
    """What a run leaves in its folder as it runs, and its results when it ends."""

    folder: Path
    """The run's folder (made if missing; ``run.folders.new_run_folder`` picks a fresh one)."""
    name: str = ""
    """The recording's name (default: "run <scenario>")."""
    rerun: str = "save"
    """"save" writes ``recording.rrd``, "serve" streams it to viewers, "off" records nothing."""
    record_every: int = 10
    """Camera frames: every k-th goes into the recording."""
    video: bool = False
    """A video of the camera with perception's overlays (``camera.webm``, camera-fed runs)."""
    live: Path | None = None
    """A folder for the run's live view (:mod:`run.live_view`), for a viewer elsewhere."""
    plots: bool = True
    """Each robot's plot as it finishes and the table's at the end (drawn in a process of their
    own, :mod:`run.plot_worker`)."""

    def __post_init__(self) -> None:
        if self.rerun not in RERUN_MODES:
            raise ValueError(f"output rerun {self.rerun!r}: expected one of {', '.join(RERUN_MODES)}")
        if self.record_every < 1:
            raise ValueError(f"output record_every {self.record_every}: expected 1 or more")


@dataclass(frozen=True, kw_only=True)
class RunSpec:
    """One run: the scenario's config, the backend and its settings, the stack's plug-ins,
    the seed, the feedback, and what it writes."""

    config: ArenaConfig
    """The scenario with its profile and faults laid over it (``stack.config.load_config``)."""
    profile: str | None = None
    """The profile laid over the scenario, named in the results."""
    backend: str = "twin"
    """A backend's registry name (:mod:`run.backends`)."""
    backend_options: BackendOptions = field(default_factory=BackendOptions)
    """The backend's devices (its seed is :attr:`seed`'s)."""
    seed: int = 0
    """The twin's noise, losses and faults, and the stack's randomness."""
    feedback: str = "camera"
    """"camera" (the stack sees only frames) or "truth" (the backend's ground truth)."""
    controller: str | Steering | None = None
    """A controller's registry name instead of the config's, or a controller built elsewhere
    (a lab program's pilot)."""
    safety: str | None = None
    """A safety filter's registry name instead of the config's."""
    planner_workers: int | None = None
    """The fleet planner's processes (None: one per core)."""
    output: OutputSpec | None = None
    """None: the run writes nothing (cells, soak episodes, the lab's check)."""
