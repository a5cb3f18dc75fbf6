"""A mission as it stands, copied on the loop's thread to be read on any other.

The report, the results on disk (summary, CSVs, plots) and the console's
download read a :class:`MissionSnapshot`, not the live mission: taking one
copies lists of references (a fraction of a millisecond for a ten-minute run),
so the work of turning it into figures, files and archives is done off the
loop while it goes on ticking.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from stack.runtime.records import RunRecords
from stack.runtime.report import MissionReport, robot_report

if TYPE_CHECKING:
    from stack.config.schema import ArenaConfig
    from stack.occupancy import OccupancyMap
    from stack.runtime.fleet import RobotSlot
    from stack.runtime.mission import Mission
    from stack.safety.holds import Hold


@dataclass(frozen=True, kw_only=True)
class MissionSnapshot:
    config: ArenaConfig
    ids: list[int]
    duration_s: float
    """Backend time since the mission started [s]."""
    iterations: int
    records: RunRecords
    slots: dict[int, RobotSlot]
    holds: list[Hold]
    """Every hold the safety filter put on a robot so far."""
    crossings: list[dict]
    obstacles: list[np.ndarray]
    occupancy: OccupancyMap | None
    timing: dict
    lost: dict | None
    stops: dict[int, dict]
    controller: str
    safety_filter: str
    safety_counts: dict[str, float]
    """What the safety filter counts of its own (a barrier filter's deadlocks broken)."""
    feedback: str
    backend: str
    contacts: list[dict] | None
    """The backend's ground-truth contacts so far, where it knows them."""

    @classmethod
    def of(cls, mission: Mission, now_s: float | None = None) -> MissionSnapshot:
        """Copy what ``mission`` has done so far (on its loop's thread), its duration up to
        ``now_s`` on its clock (default: now)."""
        contacts = mission.backend.contacts
        now_s = mission.clock.now() if now_s is None else now_s
        return cls(
            config=mission.config,
            ids=list(mission.ids),
            duration_s=now_s - mission.started_s,
            iterations=mission.iterations,
            records=mission.records.copy(),
            slots={rid: copy.copy(slot) for rid, slot in mission.fleet.slots.items()},
            holds=list(mission.safety.log),
            crossings=[c.as_json() for c in mission.routes.crossings],
            obstacles=list(mission.routes.obstacles),
            occupancy=mission.routes.occupancy,
            timing={
                **mission.timing.as_json(),
                "predict_poses": mission.config.timing.predict_poses,
                "configured": mission.config.timing.model_dump(),
            },
            lost=None if mission.lost is None else mission.lost.as_json(),
            stops={rid: outcome.as_json() for rid, outcome in mission.stops.items()},
            controller=mission.controller.name,
            safety_filter=mission.safety.name,
            safety_counts=mission.safety.counts(),
            feedback=mission.feedback,
            backend=mission.backend.name,
            contacts=None if contacts is None else list(contacts()),
        )

    def report(self, wall_s: float) -> MissionReport:
        """The mission's figures so far; ``wall_s``: the wall time it took."""
        robots = {
            rid: robot_report(self.records, self.slots[rid], self.holds)
            for rid in self.ids
            if rid in self.records.robots()
        }
        return MissionReport(
            duration_s=self.duration_s,
            wall_s=wall_s,
            iterations=self.iterations,
            robots=robots,
            holds=[h.as_json() for h in self.holds],
            crossings=self.crossings,
            real_time_factor=self.duration_s / wall_s if wall_s > 0 else math.inf,
            timing=self.timing,
            lost=self.lost,
            stops=self.stops,
        )
