"""Calls queued by other threads for the loop's thread to run between ticks.

A web server's thread (or any other) puts a call and gets a future; the loop
runs every queued call when it is between ticks, so nothing acts in the middle
of one. The future holds the call's result or the exception it raised.
"""

from __future__ import annotations

import queue
from collections.abc import Callable
from concurrent.futures import Future
from typing import Any


class QueueFull(RuntimeError):
    """A bounded queue holds as many calls as it may: this one was not queued."""


class CallQueue:
    def __init__(self, limit: int | None = None) -> None:
        """``limit``: the most calls it holds (None: no bound; put from several threads at once,
        it may take a few more)."""
        self.limit = limit
        self._calls: queue.SimpleQueue[tuple[Callable[[], Any], Future]] = queue.SimpleQueue()

    def put(self, call: Callable[[], Any]) -> Future:
        """Queue ``call()`` (from any thread); the future completes when the loop has run it.
        Raises :class:`QueueFull` when the queue is at its limit."""
        if self.limit is not None and self._calls.qsize() >= self.limit:
            raise QueueFull(f"{self.limit} calls are queued already")
        future: Future = Future()
        self._calls.put((call, future))
        return future

    def run_pending(self, most: int | None = None) -> int:
        """Run the queued calls (on the loop's thread), at most ``most`` of them (None: all
        queued); returns how many were taken."""
        if self._calls.empty():  # the loop asks every tick: the usual answer, at once
            return 0
        done = 0
        while most is None or done < most:
            try:
                call, future = self._calls.get_nowait()
            except queue.Empty:
                return done
            done += 1
            if not future.set_running_or_notify_cancel():
                continue
            try:
                future.set_result(call())
            except Exception as exc:  # the caller gets every failure through its future
                future.set_exception(exc)
        return done

    def fail_pending(self, error: Exception) -> None:
        """Refuse every call still queued with ``error`` (the loop is going away)."""
        while True:
            try:
                _, future = self._calls.get_nowait()
            except queue.Empty:
                return
            if future.set_running_or_notify_cancel():
                future.set_exception(error)
