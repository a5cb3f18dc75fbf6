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
    from stack.perception.calibration import TableCalibration
    from stack.runtime.fleet import RobotSlot
    from stack.runtime.parts import MissionParts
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
    ended_by: str
    """How the run ended (:attr:`~stack.runtime.run_clock.RunClock.ended_by`); "" while it
    runs, before it began, or when it raised."""
    calibration: TableCalibration
    """The table's calibration as perception holds it (pixels <-> metres)."""
    drawn_circles: tuple[float, float, float] | None
    """The safety filter's circles round each robot, to draw (radius, front and rear offsets
    [m]), where its rules are circles."""

    @classmethod
    def of(cls, parts: MissionParts, now_s: float | None = None) -> MissionSnapshot:
        """Copy what the mission of ``parts`` has done so far (on its loop's thread), its
        duration up to ``now_s`` on its clock (default: now)."""
        config, backend, routes, safety = parts.config, parts.backend, parts.routes, parts.safety
        contacts = backend.contacts
        lost = parts.commands.lost
        return cls(
            config=config,
            ids=list(parts.ids),
            duration_s=parts.clock.since_start(now_s),
            iterations=parts.iterations,
            records=parts.records.copy(),
            slots={rid: copy.copy(slot) for rid, slot in parts.fleet.slots.items()},
            holds=list(safety.log),
            crossings=[c.as_json() for c in routes.crossings],
            obstacles=list(routes.obstacles),
            occupancy=routes.occupancy,
            timing={
                **parts.timing.as_json(),
                "pose_prediction": config.timing.pose_prediction,
                "configured": config.timing.model_dump(),
            },
            lost=None if lost is None else lost.as_json(),
            stops={rid: outcome.as_json() for rid, outcome in parts.stops.items()},
            controller=parts.controller.name,
            safety_filter=safety.name,
            safety_counts=safety.counts(),
            feedback=parts.feedback,
            backend=backend.name,
            contacts=None if contacts is None else list(contacts()),
            ended_by=parts.clock.ended_by,
            calibration=copy.copy(parts.perception.calibration),
            drawn_circles=safety.drawn_circles,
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
