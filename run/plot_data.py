"""What a run's plots are drawn from, taken out of its records as plain arrays: cheap to
hand to the process that draws them (:mod:`run.plot_worker`)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from stack.config.schema import ArenaConfig
from stack.occupancy import OccupancyMap
from stack.runtime.records import RunRecords
from stack.runtime.snapshot import MissionSnapshot

ROBOT_SERIES = (
    "t_s",
    "heading_unwrapped_rad",
    "heading_error_rad",
    "position_error_m",
    "left_rpm",
    "right_rpm",
)
"""The columns a robot's plot shows."""


def robot_series(records: RunRecords, robot_id: int) -> dict[str, np.ndarray]:
    """A robot's plotted columns, as recorded so far."""
    return {name: records.column(robot_id, name) for name in ROBOT_SERIES}


@dataclass(frozen=True)
class TablePlot:
    """Everything the table's plot shows."""

    config: ArenaConfig
    obstacles: list[np.ndarray]
    occupancy: OccupancyMap | None
    routes: dict[int, np.ndarray]
    """Each robot's first planned route."""
    driven: dict[int, np.ndarray]
    """Each robot's driven path, (N, 2) [m]."""

    @classmethod
    def of(cls, config: ArenaConfig, snapshot: MissionSnapshot) -> TablePlot:
        records = snapshot.records
        routes = {
            rid: s.first_plan.route
            for rid, s in snapshot.slots.items()
            if s.first_plan is not None and s.first_plan.solved
        }
        driven = {
            rid: np.column_stack([records.column(rid, "x_m"), records.column(rid, "y_m")])
            for rid in records.robots()
        }
        return cls(config, snapshot.obstacles, snapshot.occupancy, routes, driven)


def draw_robot(path: Path, robot_id: int, series: dict[str, np.ndarray]) -> None:
    from run.plots import plot_robot

    plot_robot(path, robot_id, series)


def draw_table(path: Path, table: TablePlot) -> None:
    from run.plots import plot_table

    plot_table(path, table.config, table.obstacles, table.occupancy, table.routes, table.driven)
