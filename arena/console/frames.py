"""Camera frames for the browsers: JPEG-encoded on a thread of their own, newest first.

The loop hands over the newest frame and the state that goes with it
(:meth:`FrameEncoder.offer`) and goes on; the encoder scales it to the page's
width, encodes it and publishes the state, stamped with the frame's number,
then the JPEG. A frame offered while the last is still being encoded replaces
any waiting one: the loop never waits for the encoder, and the browsers get
the newest picture.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from arena.console.outbound import State


class FrameEncoder:
    def __init__(
        self, publish: Callable[[dict[str, Any] | bytes], None], width_px: int, quality: int
    ) -> None:
        self.publish, self.width_px, self.quality = publish, width_px, quality
        self.sent = 0
        self._slot: tuple[np.ndarray, State] | None = None
        self._ready = threading.Event()
        self._closing = threading.Event()
        self._thread = threading.Thread(target=self._run, name="console-jpeg", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def offer(self, image: np.ndarray, state: State) -> None:
        """From the loop's thread: the newest frame and its state, to send once encoded."""
        self._slot = (image, state)
        self._ready.set()

    def close(self, timeout_s: float) -> None:
        self._closing.set()
        self._ready.set()
        if self._thread.is_alive():
            self._thread.join(timeout_s)

    def _run(self) -> None:
        import cv2

        while not self._closing.is_set():
            self._ready.wait()
            self._ready.clear()
            slot, self._slot = self._slot, None
            if slot is None:
                continue
            image, state = slot
            h, w = image.shape[:2]
            width = min(self.width_px, w)
            small = cv2.resize(image, (width, round(h * width / w)), interpolation=cv2.INTER_AREA)
            ok, jpeg = cv2.imencode(".jpg", small, [cv2.IMWRITE_JPEG_QUALITY, self.quality])
            if not ok:
                continue
            self.sent += 1
            state.frame = self.sent
            state.wall_ms = time.time() * 1e3
            self.publish(state.json_dict())
            self.publish(jpeg.tobytes())
