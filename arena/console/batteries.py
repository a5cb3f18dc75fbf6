"""Every robot asked for its battery now and then (wall time), as the reference's GUI showed it."""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from stack.runtime.mission import Mission


class BatteryPoll:
    def __init__(self, every_s: float) -> None:
        self.every_s = every_s
        self._asked_s = -math.inf

    def between_ticks(self, mission: Mission | None) -> None:
        """Ask each of ``mission``'s robots, if ``every_s`` has passed since the last time."""
        now = time.perf_counter()
        if mission is not None and now - self._asked_s >= self.every_s:
            self._asked_s = now
            for rid in mission.ids:
                mission.commands.battery(rid)
