"""How much one browser may ask of the console, and how much it may leave unread.

A page drives a robot by hand at 10 commands a second and sends a click's
command now and then; :data:`COMMANDS_PER_S` leaves three times that, with a
burst of :data:`BURST` (a page that reconnects and plans every robot at
once). Stops are never limited: they go ahead of everything
(:mod:`arena.console.session`).

What the console sends a browser that does not read piles up in its outbox;
past :data:`OUTBOX_LIMIT` events the browser is told, and disconnected (a page
that reconnects gets the whole picture again), rather than have its events
dropped unsaid or the server's memory grow without bound.
"""

from __future__ import annotations

import time
from collections.abc import Callable

COMMANDS_PER_S = 30.0
BURST = 60
OUTBOX_LIMIT = 2000
"""Events (replies, routes, holds...) waiting for one browser; states and frames are only ever
the newest one."""


class CommandBudget:
    """A token bucket: ``rate`` commands a second on average, ``burst`` at once."""

    def __init__(
        self, rate: float = COMMANDS_PER_S, burst: int = BURST, clock: Callable[[], float] = time.monotonic
    ) -> None:
        self.rate, self.burst, self.clock = rate, burst, clock
        self._tokens = float(burst)
        self._at = clock()

    def take(self) -> bool:
        """True if one more command fits the budget now (and spends it)."""
        now = self.clock()
        self._tokens = min(self.burst, self._tokens + (now - self._at) * self.rate)
        self._at = now
        if self._tokens < 1.0:
            return False
        self._tokens -= 1.0
        return True

    def refusal(self) -> str:
        return (
            f"too many commands: at most {self.rate:g} a second from one page, {self.burst} at once "
            "(stops are never limited)"
        )
