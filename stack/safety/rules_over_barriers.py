"""``safety.filter = "circle_rules_barriers"``: the reference's circle rules, with the barrier
certificates under them.

The rules decide as the reference did (who is held, for whom, when a held robot replans);
what they let through then passes the barriers (:mod:`stack.safety.barriers`), which bend
it as little as keeps the robots apart, off the obstacles and within the wheels. The rules'
holds, stops and replans are reported as the circle rules' are; the barriers' counts are
added to them. Each part takes its own settings (``[safety.circle_rules]``,
``[safety.barriers]``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from stack.safety.barriers import BarrierFilter
from stack.safety.monitor import CollisionMonitor

if TYPE_CHECKING:
    import numpy as np

    from stack.config.schema import ArenaConfig, SafetyConfig
    from stack.occupancy import OccupancyMap


class RulesOverBarriers(CollisionMonitor):
    name = "circle_rules_barriers"
    displaces = True
    on_predicted_poses = True

    def __init__(
        self, config: SafetyConfig, robot_ids: list[int], body_radius_m: float, barriers: BarrierFilter
    ) -> None:
        super().__init__(config, robot_ids, body_radius_m)
        self.barriers = barriers
        self.route_clearance_m = barriers.route_clearance_m

    @classmethod
    def from_config(cls, config: ArenaConfig, robot_ids: list[int]) -> RulesOverBarriers:
        from stack.occupancy import robot_radius_m

        barriers = BarrierFilter.from_config(config, robot_ids)
        return cls(config.safety, robot_ids, robot_radius_m(config), barriers)

    def bend(
        self, poses: np.ndarray, v: np.ndarray, w: np.ndarray, t_s: float
    ) -> tuple[np.ndarray, np.ndarray]:
        # the barriers see this tick as the rules did (which poses are stale); a robot the
        # rules hold comes with (0, 0) and, like one at its goal, makes way if it must (but
        # does not step aside: the rules hold it for a reason), and one stopped for its own
        # state (stale pose, radio) stands
        barriers = self.barriers
        barriers.seen, barriers.stop = self.seen, self.must_stand
        barriers.yielding = self.yielding | (self.stop & ~self.must_stand)
        barriers.home = self.home  # only those step aside for a stuck neighbour
        return barriers.bend(poses, v, w, t_s)

    def use_map(self, occupancy: OccupancyMap) -> None:
        self.barriers.use_map(occupancy)

    def counts(self) -> dict[str, float]:
        return {**self.barriers.counts(), **super().counts()}
