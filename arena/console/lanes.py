"""The two lanes of work the browsers give the console's loop, run on its thread between ticks.

The urgent lane takes stops, hellos and snapshots: it is unbounded and runs whole at every
round of the loop; a stop put in it (:meth:`CommandLanes.once`) wakes a paced twin's wait,
and the same stop asked again before it ran shares its future, so a flood of stops costs
one. Every other command
waits in a bounded queue, :data:`PER_ROUND` a round (a burst is spread over ticks, not one
gap), and one that finds it full is refused at once, saying so.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Hashable
from concurrent.futures import Future
from typing import Any

from stack.runtime.call_queue import CallQueue

QUEUE_LIMIT = 64
"""Commands (other than stops) waiting for the loop, from every browser together."""
PER_ROUND = 8
"""Queued commands the loop runs between two ticks."""


class CommandLanes:
    def __init__(self) -> None:
        self.wake: Callable[[], None] = lambda: None
        """Cuts the running loop's wait short (the session sets it to its loop's)."""
        self.urgent = CallQueue()
        self.queued = CallQueue(QUEUE_LIMIT)
        """Raises :class:`~stack.runtime.call_queue.QueueFull` when full."""
        self._lock = threading.Lock()
        self._pending: dict[Hashable, Future] = {}

    def once(self, key: Hashable, call: Callable[[], Any]) -> Future:
        """``call`` in the urgent lane, the loop woken for it; or the future of the call under
        ``key`` not yet run."""
        with self._lock:
            pending = self._pending.get(key)
            if pending is not None:
                return pending

            def run() -> Any:
                with self._lock:
                    self._pending.pop(key, None)
                return call()

            future = self.urgent.put(run)
            self._pending[key] = future
        self.wake()
        return future

    def run_round(self) -> None:
        """Between two ticks: all of the urgent lane, then a few queued commands."""
        self.urgent.run_pending()
        self.queued.run_pending(PER_ROUND)

    def fail_pending(self, error: Exception) -> None:
        """Refuse everything still waiting in either lane (the loop is going away)."""
        self.queued.fail_pending(error)
        self.urgent.fail_pending(error)
