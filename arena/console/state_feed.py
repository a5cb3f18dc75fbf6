"""The loop's state for the pages: after ticks at ``frame_hz``, with the newest camera frame
(JPEG-encoded on a thread of its own, :mod:`arena.console.frames`), and twice a second while
the twin is paused or no mission runs. While no browser watches, no state is built and no
frame encoded: the loop never waits for a browser.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, Protocol

from arena.console.frames import FrameEncoder
from arena.console.outbound import State

if TYPE_CHECKING:
    from arena.console.listeners import PageListeners
    from arena.console.options import ConsoleOptions
    from stack.runtime.loop import Pacing
    from stack.runtime.mission import Mission

IDLE_HZ = 2.0
"""States a second while paused or with no mission."""


class Source(Protocol):
    """What the state is taken from: the console's session."""

    mission: Mission | None
    pacing: Pacing
    error: str


def state_of(source: Source) -> State:
    mission = source.mission
    return State.of(
        None if mission is None else mission.view(),
        None if mission is None else mission.config.robot.battery,
        paused=source.pacing.paused,
        speed=source.pacing.speed,
        error=source.error,
    )


class StateFeed:
    def __init__(
        self,
        publish: Callable[[dict[str, Any] | bytes], None],
        listeners: PageListeners,
        options: ConsoleOptions,
    ) -> None:
        """``options``: the frames' rate, width and JPEG quality."""
        self.publish, self.listeners, self.frame_hz = publish, listeners, options.frame_hz
        self.watchers = 0
        """Browsers connected (the ASGI app counts them)."""
        self.frames = FrameEncoder(publish, options.frame_width_px, options.jpeg_quality)
        self._last_sent_s = -math.inf

    def send(self, source: Source, idle: bool = False) -> None:
        """The state of ``source``, if one is due and a browser watches; with the newest frame
        after a tick."""
        if self.watchers == 0:
            return
        now = time.perf_counter()
        period = 1.0 / (IDLE_HZ if idle else self.frame_hz)
        if now - self._last_sent_s < 0.9 * period:  # ticks come on a grid: do not miss one by jitter
            return
        self._last_sent_s = now
        message = state_of(source)
        frame = None if idle else self.listeners.take_frame()
        if frame is not None:
            self.frames.offer(frame.image, message)
        else:
            self.publish(message.json_dict())
