"""Wall-clock time for the hardware backend (the twin's clock is simulated)."""

from __future__ import annotations

import time


class RealClock:
    """Implements :class:`stack.runtime.backend.Clock` on the host's monotonic clock."""

    def now(self) -> float:
        return time.monotonic()

    def sleep_until(self, t_s: float) -> None:
        delay = t_s - time.monotonic()
        if delay > 0:
            time.sleep(delay)
