"""The run's own state: the backend's clock, when the run on it started, and how it ended.

Every time a run writes down (a row's ``t_s``, a lost device's, a robot's arrival, the
view's and the snapshot's) is counted from the start on this clock. The loop
(:class:`~stack.runtime.loop.MissionLoop`) alone starts it and says how the run ended; the
mission's stages, its view and its snapshot only read it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from stack.runtime.backend import Clock


class RunClock:
    def __init__(self, clock: Clock, *, simulated: bool = False) -> None:
        self._clock = clock
        self.simulated = simulated
        """The backend's clock is simulated (the twin's), not the wall's."""
        self._started_s = 0.0
        self._ended_by = ""

    def now(self) -> float:
        """The backend's time [s]."""
        return self._clock.now()

    def sleep_until(self, t_s: float) -> None:
        self._clock.sleep_until(t_s)

    @property
    def started_s(self) -> float:
        """When the run began on the backend's clock [s] (0 before a loop has run)."""
        return self._started_s

    @property
    def ended_by(self) -> str:
        """How the last run ended: "finished" (every robot settled), "time ran out", a lost
        device, what stopped it; "" while it runs, before it began, or when it raised."""
        return self._ended_by

    def since_start(self, t_s: float | None = None) -> float:
        """``t_s`` (default: now) on the backend's clock, counted from the run's start [s]."""
        return (self._clock.now() if t_s is None else t_s) - self._started_s

    def begin(self) -> float:
        """The run starts now (the loop's call); returns when, on the backend's clock."""
        self._started_s = self._clock.now()
        self._ended_by = ""
        return self._started_s

    def end(self, ended_by: str) -> None:
        """The run has ended, so (the loop's call)."""
        self._ended_by = ended_by
