"""The real overhead camera: an OpenCV capture behind the stack's Camera interface.

The source is a device index (``0``), a device path (``/dev/video0``), a video
file or a stream URL (``http://127.0.0.1:8080/stream.mjpg``). The reference
settings from the camera config are asked for where the driver takes them
(1280x720, MJPG, 30 fps, fixed focus, brightness, contrast, saturation,
sharpness, auto exposure); what the driver refuses is reported in
``refused``. Frames carry the host's monotonic time of arrival; gaps in the
expected frame rhythm count as dropped frames. When the device goes away the
camera tries to open it again, no more often than ``reconnect_every_s``.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from dataclasses import dataclass, field

import cv2
import numpy as np

from stack.config.schema import CameraConfig
from stack.messages import Frame

log = logging.getLogger(__name__)


READ_TIMEOUT_MS = 1000
"""A read that gets nothing for this long fails (the stream is reopened), rather than hanging."""


class CameraError(RuntimeError):
    """The camera cannot be opened or read; the message says which source and why."""


@dataclass(frozen=True)
class CaptureSettings:
    """The reference system's C920 settings (DESIGN: 1280x720 MJPEG at 30 fps)."""

    fourcc: str = "MJPG"
    autofocus: float = 0.0
    focus: float = 0.0
    brightness: float = 130.0
    contrast: float = 120.0
    saturation: float = 120.0
    sharpness: float = 120.0
    auto_exposure: float = 3.0
    """V4L2's aperture-priority (automatic) exposure."""


@dataclass
class CameraStats:
    frames: int = 0
    dropped: int = 0
    reconnects: int = 0
    read_failures: int = 0
    stalls: int = 0
    """Reads that waited ``frame_timeout_s`` for a new frame in vain."""
    refused: list[str] = field(default_factory=list)


def parse_source(source: str | int) -> str | int:
    """A bare number is a device index; anything else a path or URL."""
    if isinstance(source, int):
        return source
    return int(source) if source.isdigit() else source


class OpenCVCamera:
    """Implements :class:`stack.runtime.backend.Camera` for a real capture.

    A reader thread owns the capture and keeps the newest frame; ``read``
    waits at most ``frame_timeout_s`` for a frame it has not returned yet, so
    a stalled stream or a device gone away gives None (counted in
    ``stats.stalls``) instead of blocking the control loop, whose camera
    watchdog then stops the robots.
    """

    def __init__(
        self,
        source: str | int,
        config: CameraConfig,
        settings: CaptureSettings | None = None,
        *,
        reconnect_every_s: float = 1.0,
        frame_timeout_s: float = 0.5,
        latency_s: float = 0.0,
        clock=time.monotonic,
    ) -> None:
        self.source = parse_source(source)
        self.latency_s = latency_s
        """How long before its arrival each frame was exposed (``timing.pose_latency_s``): a
        frame is dated so, as the twin dates its own [s]."""
        self.config = config
        self.settings = settings or CaptureSettings()
        self.reconnect_every_s = reconnect_every_s
        self.frame_timeout_s = frame_timeout_s
        self._clock = clock
        self.stats = CameraStats()
        self._capture: cv2.VideoCapture | None = None
        self._last_try_s = -math.inf
        self._last_frame_s: float | None = None
        self._index = 0
        self._condition = threading.Condition()
        self._newest: Frame | None = None
        self._returned = -1
        self._stop = threading.Event()
        self._open(first=True)
        self._thread = threading.Thread(target=self._reader, name="camera", daemon=True)
        self._thread.start()

    @property
    def refused(self) -> list[str]:
        return self.stats.refused

    def _open(self, first: bool = False) -> bool:
        self._last_try_s = self._clock()
        timeouts = [cv2.CAP_PROP_OPEN_TIMEOUT_MSEC, 3000, cv2.CAP_PROP_READ_TIMEOUT_MSEC, READ_TIMEOUT_MS]
        capture = cv2.VideoCapture(self.source, cv2.CAP_ANY, timeouts)
        if not capture.isOpened():
            capture.release()
            if first:
                raise CameraError(f"camera {self.source!r}: cannot open it (no such device, file or stream)")
            return False
        if isinstance(self.source, int) or str(self.source).startswith("/dev/"):
            self._configure(capture)
        self._capture = capture
        if not first:
            self.stats.reconnects += 1
            log.warning("camera %r: reconnected", self.source)
        return True

    def _configure(self, capture: cv2.VideoCapture) -> None:
        """Ask for every setting; note the ones the driver does not keep."""
        s, c = self.settings, self.config
        wishes = [
            ("fourcc", cv2.CAP_PROP_FOURCC, float(cv2.VideoWriter.fourcc(*s.fourcc))),
            ("width_px", cv2.CAP_PROP_FRAME_WIDTH, float(c.width_px)),
            ("height_px", cv2.CAP_PROP_FRAME_HEIGHT, float(c.height_px)),
            ("fps", cv2.CAP_PROP_FPS, float(c.fps)),
            ("autofocus", cv2.CAP_PROP_AUTOFOCUS, s.autofocus),
            ("focus", cv2.CAP_PROP_FOCUS, s.focus),
            ("brightness", cv2.CAP_PROP_BRIGHTNESS, s.brightness),
            ("contrast", cv2.CAP_PROP_CONTRAST, s.contrast),
            ("saturation", cv2.CAP_PROP_SATURATION, s.saturation),
            ("sharpness", cv2.CAP_PROP_SHARPNESS, s.sharpness),
            ("auto_exposure", cv2.CAP_PROP_AUTO_EXPOSURE, s.auto_exposure),
        ]
        refused = []
        for name, prop, value in wishes:
            if not capture.set(prop, value) or abs(capture.get(prop) - value) > 1e-3 * max(abs(value), 1.0):
                refused.append(name)
        self.stats.refused = refused
        if refused:
            log.warning("camera %r refused settings: %s", self.source, ", ".join(refused))

    def _reader(self) -> None:
        try:
            self._read_frames()
        finally:
            # Only this thread touches the capture: releasing it while a read is
            # under way elsewhere would free memory the read still uses.
            if self._capture is not None:
                self._capture.release()
                self._capture = None

    def _read_frames(self) -> None:
        while not self._stop.is_set():
            if self._capture is None:
                if self._clock() - self._last_try_s >= self.reconnect_every_s:
                    self._open()
                else:
                    time.sleep(0.01)
                continue
            ok, image = self._capture.read()
            now = self._clock()
            if not ok or image is None:
                self.stats.read_failures += 1
                self._capture.release()
                self._capture = None
                log.warning("camera %r: no frame; trying to reopen it", self.source)
                continue
            period = 1.0 / self.config.fps
            if self._last_frame_s is not None:
                missed = int(round((now - self._last_frame_s) / period)) - 1
                if missed > 0:
                    self.stats.dropped += missed
                    self._index += missed
            self._last_frame_s = now
            self.stats.frames += 1
            frame = Frame(image=np.ascontiguousarray(image), t_s=now - self.latency_s, index=self._index)
            self._index += 1
            with self._condition:
                self._newest = frame
                self._condition.notify_all()

    def read(self) -> Frame | None:
        """The newest frame not returned yet; None after ``frame_timeout_s`` without one."""
        with self._condition:
            arrived = self._condition.wait_for(
                lambda: self._newest is not None and self._newest.index != self._returned,
                self.frame_timeout_s,
            )
            newest = self._newest
            if not arrived or newest is None:
                self.stats.stalls += 1
                return None
            self._returned = newest.index
            return newest

    def poll(self) -> Frame | None:
        """The newest frame not returned yet, or None at once when none has arrived."""
        with self._condition:
            newest = self._newest
            if newest is None or newest.index == self._returned:
                return None
            self._returned = newest.index
            return newest

    def close(self) -> None:
        """Stop the reader; it releases the capture once its current read returns."""
        self._stop.set()
        self._thread.join(timeout=READ_TIMEOUT_MS / 1000 + 2.0)
