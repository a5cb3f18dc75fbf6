"""A video of a run's camera, with what perception saw drawn over it (markers, ids, headings,
obstacle outlines, the guard band's edge): WebM (VP8), which browsers play, written by
OpenCV's FFmpeg-backed ``VideoWriter``.

Drawing a frame costs about 2 ms; encoding one 640 px wide about 10 ms (at 960 px, 25 ms;
at the camera's 1280, 40), so the loop only hands each frame and what perception saw in it
to a thread of its own, through a short queue, which draws, scales and encodes; a frame
that finds the queue full is dropped (counted) rather than stalling the loop.
"""

from __future__ import annotations

import logging
import queue
import threading
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from stack.perception.types import Observation
    from stack.runtime.events import Ticked
    from stack.runtime.mission import Mission
    from stack.runtime.snapshot import MissionSnapshot

log = logging.getLogger(__name__)

FOURCC = "VP80"


def drawn_frame(
    snapshot: MissionSnapshot, image: np.ndarray, observation: Observation, max_width: int
) -> np.ndarray:
    """A camera frame with what perception saw in it drawn over it (with the calibration and
    the map of the mission's ``snapshot``, taken on the loop's thread), scaled down to at most
    ``max_width`` pixels wide (an even height: the encoders want one)."""
    import cv2

    from stack.perception.annotate import annotate

    drawn = annotate(image, observation, snapshot.calibration, snapshot.occupancy)
    height, width = drawn.shape[:2]
    if width > max_width:
        scale = max_width / width
        size = (max_width, round(height * scale) // 2 * 2)
        drawn = cv2.resize(drawn, size, interpolation=cv2.INTER_AREA)
    return drawn


class CameraVideo:
    """Every ``every``-th camera frame of ``mission``, drawn over, scaled to at most
    ``max_width`` pixels wide, into ``path`` at the rate that makes."""

    def __init__(self, path: Path, mission: Mission, *, every: int = 3, max_width: int = 640) -> None:
        from stack.runtime.events import Ticked

        self.path = path
        self.mission = mission
        self.every = every
        self.max_width = max_width
        self.fps = mission.config.camera.fps / every
        self.frames = 0
        self.dropped = 0
        self._seen = 0
        self._queue: queue.Queue[tuple[MissionSnapshot, np.ndarray, Observation] | None] = queue.Queue(
            maxsize=8
        )
        self._thread = threading.Thread(target=self._write, name="camera-video", daemon=True)
        self._thread.start()
        mission.bus.subscribe(self._tick, Ticked)

    def _tick(self, event: Ticked) -> None:
        if event.frame is None or event.observation is None:
            return
        self._seen += 1
        if (self._seen - 1) % self.every:
            return
        try:  # a frame is a new array each tick (the camera's, the renderer's): no copy
            self._queue.put_nowait((self.mission.snapshot(), event.frame.image, event.observation))
        except queue.Full:
            self.dropped += 1

    def _write(self) -> None:
        import cv2

        writer = None
        broken = False
        while (seen := self._queue.get()) is not None:
            if broken:
                continue  # drained, so that the loop never waits on a queue no one reads
            image = drawn_frame(*seen, self.max_width)
            if writer is None:
                height, width = image.shape[:2]
                fourcc = cv2.VideoWriter.fourcc(*FOURCC)
                writer = cv2.VideoWriter(str(self.path), fourcc, self.fps, (width, height))
                if not writer.isOpened():
                    log.warning(
                        "%s: this OpenCV cannot write %s video; no video of the run", self.path, FOURCC
                    )
                    broken = True
                    continue
            writer.write(image)
            self.frames += 1
        if writer is not None:
            writer.release()

    def close(self) -> None:
        """Write what is queued and close the file."""
        self._queue.put(None)
        self._thread.join()
        if self.dropped:
            log.info(
                "%s: %d frames, %d dropped (the encoder fell behind)", self.path, self.frames, self.dropped
            )
