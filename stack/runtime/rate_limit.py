"""Logging that a failing device cannot flood: one line per cause per period, with a count of
what was held back (a dead serial port fails every send, hundreds of times a second)."""

from __future__ import annotations

import logging
import time
from collections.abc import Callable


class RateLimitedLog:
    def __init__(
        self, logger: logging.Logger, period_s: float = 1.0, clock: Callable[[], float] = time.monotonic
    ) -> None:
        self.logger, self.period_s, self.clock = logger, period_s, clock
        self._last: dict[str, float] = {}
        self._held: dict[str, int] = {}
        self.counts: dict[str, int] = {}
        """Every occurrence of each cause, logged or not."""

    def log(self, level: int, cause: str, message: str, *args: object) -> bool:
        """Log ``message`` unless ``cause`` was logged less than a period ago; True if logged."""
        self.counts[cause] = self.counts.get(cause, 0) + 1
        now = self.clock()
        if now - self._last.get(cause, -float("inf")) < self.period_s:
            self._held[cause] = self._held.get(cause, 0) + 1
            return False
        held = self._held.pop(cause, 0)
        suffix = f" (and {held} more like it in the last {self.period_s:g} s)" if held else ""
        self.logger.log(level, message + suffix, *args)
        self._last[cause] = now
        return True

    def warning(self, cause: str, message: str, *args: object) -> bool:
        return self.log(logging.WARNING, cause, message, *args)

    def error(self, cause: str, message: str, *args: object) -> bool:
        return self.log(logging.ERROR, cause, message, *args)


class RateLimitFilter(logging.Filter):
    """The same limit for a library's logger: records of one message template pass once per
    period, the next that passes saying how many were held back. ``on_record`` sees every
    record first (a device's driver says in its log lines that the port is gone), and drops it
    by returning False (one the device's owner reports in its own words)."""

    def __init__(
        self,
        period_s: float = 1.0,
        clock: Callable[[], float] = time.monotonic,
        on_record: Callable[[logging.LogRecord], bool | None] | None = None,
    ) -> None:
        super().__init__()
        self.period_s, self.clock, self.on_record = period_s, clock, on_record
        self._last: dict[str, float] = {}
        self._held: dict[str, int] = {}

    def filter(self, record: logging.LogRecord) -> bool:
        if self.on_record is not None and self.on_record(record) is False:
            return False
        cause = str(record.msg)
        now = self.clock()
        if now - self._last.get(cause, -float("inf")) < self.period_s:
            self._held[cause] = self._held.get(cause, 0) + 1
            return False
        held = self._held.pop(cause, 0)
        if held:
            record.msg = f"{record.msg} (and {held} more like it in the last {self.period_s:g} s)"
        self._last[cause] = now
        return True
