"""What a running mission leaves in its folder: the positions for the fleet's figures, the
rerun recording, the camera's video and the live view. :func:`run.opening.open_run` opens it
from a run's :class:`~run.spec.OutputSpec`; the console keeps its own beside its archive."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import numpy as np

    from run.live_view import LiveView
    from run.recording import RecordingListener, RunRecording
    from run.results import PositionLog
    from run.video import CameraVideo
    from stack.config.schema import ArenaConfig
    from stack.runtime.mission import Mission


class RunOutput:
    """What a running mission leaves in its folder ``out``: the positions every tick (the
    backend's truth where it has one), unless ``rerun`` is "off" the rerun recording ("save"
    writes ``recording.rrd``, "serve" streams it to viewers), and with ``video`` the camera
    with perception's overlays (``camera.webm``, camera-fed runs); with ``live`` a folder, the
    run's live view in it (:mod:`run.live_view`). ``truth``: the backend's ground truth, where
    it has one."""

    def __init__(
        self,
        out: Path,
        config: ArenaConfig,
        mission: Mission,
        truth: Callable[[], np.ndarray] | None,
        *,
        name: str,
        rerun: str = "save",
        frame_every: int = 10,
        video: bool = False,
        live: Path | None = None,
    ) -> None:
        from run.results import PositionLog
        from stack.runtime.events import Ticked

        self.out = out
        self.positions: PositionLog = PositionLog(truth=truth)
        mission.bus.subscribe(self.positions.on_tick, Ticked)
        self.recording: RunRecording | None = None
        self.listener: RecordingListener | None = None
        if rerun != "off":  # (rerun's import alone is most of a second: only where it records)
            from run.recording import RecordingListener, RunRecording

            self.recording = RunRecording(out / "recording.rrd", config, name=name, mode=rerun)
            self.listener = RecordingListener(
                self.recording, mission.ids, truth=truth, frame_every=frame_every
            )
            self.listener.subscribe(mission.bus)
        self.video: CameraVideo | None = None
        if video:
            from run.video import CameraVideo

            self.video = CameraVideo(out / "camera.webm", mission)
        self.live: LiveView | None = None
        if live is not None:
            from run.live_view import LiveView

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
