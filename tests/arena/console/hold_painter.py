"""A safety filter the console has never heard of, with a hold reason of its own: it holds
every robot, always, for it (registered for a test as ``hold_painter``)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from stack.safety.base import SafetyFilter
from stack.safety.holds import HoldReason

if TYPE_CHECKING:
    import numpy as np

    from stack.config.schema import ArenaConfig

PAINTED = HoldReason("painted", "held by the test's own filter", "#12ab34")


class HoldPainter(SafetyFilter):
    name = "hold_painter"
    hold_reasons = (PAINTED,)
    drawn_circles = (0.045, 0.03, 0.03)

    @classmethod
    def from_config(cls, config: ArenaConfig, robot_ids: list[int]) -> HoldPainter:
        return cls(robot_ids)

    def rules(
        self, poses: np.ndarray, seen: np.ndarray, active: np.ndarray, t_s: float
    ) -> dict[int, tuple[HoldReason, set[int]]]:
        return {k: (PAINTED, set()) for k in range(len(self.ids))}
