"""When the twin's camera exposes and when the stack gets each exposure: the timing chain of
``config.timing`` on the simulated clock.

Exposures fall on camera frames; at the perception rate the newest frame at
each 1/rate is the one perceived (at the camera rate, every frame). What an
exposure saw is taken at its exposure time (an event on the twin's queue), and
reaches the stack ``pose_latency_s`` later. With the defaults every frame is
delivered at its own exposure, as a camera with no latency would.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Generic, TypeVar

from stack.config.schema import ArenaConfig
from twin.events import EventQueue

T = TypeVar("T")

KEPT = 8
"""Delivered exposures kept for the stack beside those still on their way; older ones
nobody read are superseded."""


@dataclass(frozen=True, slots=True)
class Delivery(Generic[T]):
    exposure_s: float
    delivered_s: float
    frame_index: int
    """The camera frame it was (frames are k / fps)."""
    payload: T


class DeliverySchedule(Generic[T]):
    def __init__(
        self, config: ArenaConfig, events: EventQueue, take: Callable[[], T], start_s: float = 0.0
    ) -> None:
        """``take()`` records what an exposure sees, at its exposure time; the first exposure
        is the first pick at or after ``start_s``."""
        timing = config.timing
        self.frame_s = 1.0 / config.camera.fps
        rate = timing.perception_rate_hz
        self.pick_s = self.frame_s if rate is None else 1.0 / rate
        self.latency_s = timing.pose_latency_s
        self._events = events
        self._take = take
        in_flight = math.ceil(self.latency_s / self.pick_s) + 1
        self._taken: deque[Delivery[T]] = deque(maxlen=KEPT + in_flight)
        self._next_exposure_s = 0.0
        first = math.ceil(start_s / self.pick_s - 1e-9)
        while self._frame_of(first) * self.frame_s < start_s - 1e-9:
            first += 1
        self._arm(first)

    def _frame_of(self, j: int) -> int:
        """The camera frame the j-th pick perceives: the newest at or before j / rate."""
        return math.floor(j * self.pick_s / self.frame_s + 1e-9)

    def _arm(self, j: int) -> None:
        k = self._frame_of(j)
        t = k * self.frame_s
        self._next_exposure_s = t
        self._events.schedule(t, lambda: self._expose(j, k, t))

    def _expose(self, j: int, k: int, t: float) -> None:
        self._taken.append(Delivery(t, t + self.latency_s, k, self._take()))
        nxt = j + 1
        while self._frame_of(nxt) == k:  # two picks on one frame: the frame is perceived once
            nxt += 1
        self._arm(nxt)

    def next_delivery_s(self, now_s: float) -> float:
        """When the next exposure not delivered by ``now_s`` reaches the stack."""
        for item in self._taken:
            if item.delivered_s > now_s:
                return item.delivered_s
        return self._next_exposure_s + self.latency_s

    def newest_due(self, now_s: float) -> Delivery[T] | None:
        """The newest exposure delivered by ``now_s`` not handed out yet (older ones are
        superseded, as a camera reader keeps only its newest frame)."""
        due = None
        while self._taken and self._taken[0].delivered_s <= now_s + 1e-12:
            due = self._taken.popleft()
        return due
