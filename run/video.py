"""A video of a run's camera, with what perception saw drawn over it (markers, ids, headings,
obstacle outlines, the guard band's edge): WebM (VP8), which browsers play, written by
OpenCV's FFmpeg-backed ``VideoWriter``.

Drawing a frame costs about 2 ms; encoding one 640 px wide about 10 ms (at 960 px, 25 ms;
at the camera's 1280, 40), so the loop only hands each frame and what perception saw in it
to a thread of its own, through a short queue, which draws, scales and encodes; a frame
that finds the queue full is dropped (counted) rather than stalling the loop, and the
frame before it is held in its place (written again, not drawn again), so that the video
keeps its fixed rate and lasts as long as the run: its frame k is the camera's frame
k times ``every``, or the last one drawn before it.

OpenCV's FFmpeg writer prints a line on stderr for the VP8 tag, which WebM does not use
(it falls back to none, and the video plays): that line alone is held back.
"""

from __future__ import annotations

import logging
import os
import queue
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any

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
        self.held = 0
        """Frames written again in the place of dropped ones."""
        self._seen = 0
        self._slots = 0
        """The video's frames so far, written or dropped (its length once closed)."""
        self._queue: queue.Queue[tuple[int, MissionSnapshot, np.ndarray, Observation] | None] = queue.Queue(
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
        slot = self._slots
        self._slots += 1
        try:  # a frame is a new array each tick (the camera's, the renderer's): no copy
            self._queue.put_nowait((slot, self.mission.snapshot(), event.frame.image, event.observation))
        except queue.Full:
            self.dropped += 1

    def _write(self) -> None:
        import cv2

        writer = None
        broken = False
        last: np.ndarray | None = None
        while (seen := self._queue.get()) is not None:
            if broken:
                continue  # drained, so that the loop never waits on a queue no one reads
            slot, snapshot, frame, observation = seen
            image = drawn_frame(snapshot, frame, observation, self.max_width)
            if writer is None:
                height, width = image.shape[:2]
                fourcc = cv2.VideoWriter.fourcc(*FOURCC)
                with _without_tag_line():
                    writer = cv2.VideoWriter(str(self.path), fourcc, self.fps, (width, height))
                if not writer.isOpened():
                    log.warning(
                        "%s: this OpenCV cannot write %s video; no video of the run", self.path, FOURCC
                    )
                    broken = True
                    continue
            self._hold(writer, image if last is None else last, slot)
            writer.write(image)
            self.frames += 1
            last = image
        if writer is not None and last is not None:
            self._hold(writer, last, self._slots)  # the last frames were dropped: the last one holds
        if writer is not None:
            writer.release()

    def _hold(self, writer: Any, image: np.ndarray, slot: int) -> None:
        """``image`` written again until the video reaches its frame ``slot``."""
        while self.frames < slot:
            writer.write(image)
            self.frames += 1
            self.held += 1

    def close(self) -> None:
        """Write what is queued and close the file."""
        self._queue.put(None)
        self._thread.join()
        if self.dropped:
            log.info(
                "%s: %d frames, %d dropped (the encoder fell behind), the frame before each held",
                self.path,
                self.frames,
                self.dropped,
            )


TAG_LINE = (
    b"OpenCV: FFMPEG: tag 0x30385056/'VP80' is not supported with codec id 139 and format 'webm / WebM'"
)
"""What FFmpeg's writer prints for WebM's VP8 (with ``fprintf``, past OpenCV's log level)."""


@contextmanager
def _without_tag_line() -> Iterator[None]:
    """stderr caught while the writer opens, and given back without :data:`TAG_LINE` (what
    another thread wrote meanwhile is kept, a moment late)."""
    import tempfile

    sys.stderr.flush()
    with tempfile.TemporaryFile() as caught:
        kept = os.dup(2)
        os.dup2(caught.fileno(), 2)
        try:
            yield
        finally:
            os.dup2(kept, 2)
            os.close(kept)
            caught.seek(0)
            rest = [line for line in caught.read().splitlines(keepends=True) if line.rstrip() != TAG_LINE]
            if rest:
                os.write(2, b"".join(rest))
