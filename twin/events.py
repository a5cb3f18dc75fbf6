"""A time-ordered queue of things the twin must do at given simulated times."""

from __future__ import annotations

import heapq
import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass, field


@dataclass(order=True, slots=True)
class Event:
    t_s: float
    order: int
    action: Callable[[], None] = field(compare=False)
    cancelled: bool = field(default=False, compare=False)


class EventQueue:
    """Events fire in time order, ties in the order they were scheduled."""

    def __init__(self) -> None:
        self._heap: list[Event] = []
        self._counter = itertools.count()

    def schedule(self, t_s: float, action: Callable[[], None]) -> Event:
        event = Event(t_s, next(self._counter), action)
        heapq.heappush(self._heap, event)
        return event

    def next_time(self) -> float:
        while self._heap and self._heap[0].cancelled:
            heapq.heappop(self._heap)
        return self._heap[0].t_s if self._heap else math.inf

    def run_due(self, now_s: float) -> None:
        """Fire every event due at or before ``now_s`` (within a nanosecond: an event on a
        physics step's time fires on that step, whatever the rounding of the two sums)."""
        while self.next_time() <= now_s + 1e-9:
            heapq.heappop(self._heap).action()
