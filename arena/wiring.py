"""One way to wire a mission: its backend and its mission from a config and options, and what it
leaves behind as it runs (the positions for the fleet's figures, the rerun recording).

``arena run`` and the console both open their missions here, so a mission on
the table or the twin, from the command line or the page, is put together the
same way; tests, cells and experiments that read the twin's physics build theirs
with :func:`arena.twin_mission.twin_mission`, which hands them the twin itself
and builds the mission with :func:`mission_on`, as :func:`open_mission` does.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from stack.runtime.backend import BackendOptions

if TYPE_CHECKING:
    from arena.live_view import LiveView
    from arena.recording import RecordingListener, RunRecording
    from arena.results import PositionLog
    from arena.video import CameraVideo
    from stack.config.schema import ArenaConfig
    from stack.control.base import Steering
    from stack.runtime.backend import Backend
    from stack.runtime.mission import Mission


@dataclass(frozen=True, kw_only=True)
class MissionOptions:
    backend: str = "twin"
    backend_options: BackendOptions = field(default_factory=BackendOptions)
    feedback: str = "camera"
    """"camera" (the stack sees only frames) or "truth" (the backend's ground truth)."""
    controller: str | Steering | None = None
    """A controller's registry name instead of the config's, or a controller built elsewhere."""
    safety: str | None = None
    """A safety filter's registry name instead of the config's."""
    planner_workers: int | None = None
    """The fleet planner's processes (None: one per core)."""


def open_mission(config: ArenaConfig, options: MissionOptions) -> tuple[Backend, Mission]:
    """Open the backend (:class:`~stack.runtime.backend.BackendUnavailable` naming what is
    missing) and build the mission on it; the backend is closed again if the mission cannot
    be built."""
    from arena.backends import open_backend

    backend = open_backend(options.backend, config, options.backend_options)
    try:
        mission = mission_on(backend, config, options)
    except BaseException:
        backend.close()
        raise
    return backend, mission


def mission_on(backend: Backend, config: ArenaConfig, options: MissionOptions) -> Mission:
    """The mission on an open backend (:func:`open_mission`, and the twin's own for tests)."""
    from stack.runtime.mission import Mission

    return Mission(
        config,
        backend,
        feedback=options.feedback,
        controller=options.controller,
        safety=options.safety,
        seed=options.backend_options.seed,
        planner_workers=options.planner_workers,
    )


class RunOutput:
    """What a running mission leaves in its folder ``out``: the positions every tick (the
    backend's truth where it has one), unless ``rerun`` is "off" the rerun recording ("save"
    writes ``recording.rrd``, "serve" streams it to viewers), and with ``video`` the camera
    with perception's overlays (``camera.webm``, camera-fed runs); with ``live`` a folder, the
    run's live view in it (:mod:`arena.live_view`)."""

    def __init__(
        self,
        out: Path,
        config: ArenaConfig,
        mission: Mission,
        *,
        name: str,
        rerun: str = "save",
        frame_every: int = 10,
        video: bool = False,
        live: Path | None = None,
    ) -> None:
        from arena.recording import RecordingListener, RunRecording
        from arena.results import PositionLog
        from stack.runtime.events import Ticked

        self.out = out
        self.positions: PositionLog = PositionLog(truth=mission.backend.truth)
        mission.bus.subscribe(self.positions.on_tick, Ticked)
        self.recording: RunRecording | None = None
        self.listener: RecordingListener | None = None
        if rerun != "off":
            self.recording = RunRecording(out / "recording.rrd", config, name=name, mode=rerun)
            self.listener = RecordingListener(
                self.recording, mission.ids, truth=mission.backend.truth, frame_every=frame_every
            )
            self.listener.subscribe(mission.bus)
        self.video: CameraVideo | None = None
        if video:
            from arena.video import CameraVideo

            self.video = CameraVideo(out / "camera.webm", mission)
        self.live: LiveView | None = None
        if live is not None:
            from arena.live_view import LiveView

            self.live = LiveView(live, mission)

    def flush(self) -> None:
        """Send what the listener holds to the recording (on the loop's thread)."""
        if self.listener is not None:
            self.listener.flush()

    def close(self) -> None:
        if self.video is not None:
            self.video.close()
        if self.live is not None:
            self.live.close()
        if self.listener is not None and self.recording is not None:
            self.listener.close()
            self.recording.close()
