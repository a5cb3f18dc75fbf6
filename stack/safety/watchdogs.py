"""The safety filter with no rules between robots: only the watchdogs.

For experiments that study policies or controllers without the collision
monitor (``MultiNavigate(monitor=False)``, a run with ``safety.filter =
"watchdogs"``): robots whose pose is stale still stop.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from stack.safety.base import SafetyFilter
from stack.safety.holds import HoldReason

if TYPE_CHECKING:
    from stack.config.schema import ArenaConfig


class Watchdogs(SafetyFilter):
    name = "watchdogs"
    keeps_robots_apart = False
    """No rule between robots: two robots sent at each other meet."""

    @classmethod
    def from_config(cls, config: ArenaConfig, robot_ids: list[int]) -> Watchdogs:
        return cls(robot_ids)

    def rules(
        self, poses: np.ndarray, seen: np.ndarray, active: np.ndarray, t_s: float
    ) -> dict[int, tuple[HoldReason, set[int]]]:
        return {}
