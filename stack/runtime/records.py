"""Per-iteration records of every robot, kept in memory, one typed row per robot and tick."""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass, fields
from operator import attrgetter

import numpy as np


@dataclass(slots=True)
class TickRow:
    """What one control iteration records of one robot (the CSV's columns, in order).
    (Not frozen: a frozen dataclass's constructor costs a call per field, and the loop
    makes one row per robot every tick.)"""

    t_s: float
    """Time since the run started [s]."""
    x_m: float
    y_m: float
    heading_rad: float
    heading_unwrapped_rad: float
    target_x_m: float
    target_y_m: float
    heading_setpoint_rad: float
    """The bearing of the target from the robot [rad]."""
    heading_error_rad: float
    """Set-point minus heading while following a route, else 0 [rad]; NaN for a controller
    with no heading setpoint of its own (a lab program)."""
    position_error_m: float
    """Distance of the control point from the route near it [m]."""
    v_m_s: float
    w_rad_s: float
    left_rpm: float
    right_rpm: float
    state: str
    """The robot's state as the operator sees it ("running", "held", ...)."""
    monitor: str
    """The safety filter's open hold of the robot ("front_front", ...), or ""."""

    def as_tuple(self) -> tuple:
        return _AS_TUPLE(self)


COLUMNS = tuple(f.name for f in fields(TickRow))
"""The CSV header."""
_AS_TUPLE = attrgetter(*COLUMNS)
"""A row's values in the columns' order (``dataclasses.astuple`` copies each value deeply: a
hundred robots' ten minutes took 35 s to write out)."""
TEXT_COLUMNS = ("state", "monitor")


class RunRecords:
    def __init__(self) -> None:
        self._rows: dict[int, list[TickRow]] = defaultdict(list)

    def add(self, robot_id: int, row: TickRow) -> None:
        self._rows[robot_id].append(row)

    def copy(self) -> RunRecords:
        """The rows so far, in lists of their own (the rows are shared: none changes once added)."""
        copied = RunRecords()
        for rid, rows in self._rows.items():
            copied._rows[rid] = rows.copy()
        return copied

    def robots(self) -> list[int]:
        return sorted(self._rows)

    def rows(self, robot_id: int) -> list[TickRow]:
        return self._rows[robot_id]

    def column(self, robot_id: int, name: str) -> np.ndarray:
        if name not in COLUMNS:
            raise KeyError(f"no column {name!r}: the columns are {', '.join(COLUMNS)}")
        values = [getattr(row, name) for row in self._rows[robot_id]]
        return np.array(values, dtype=object if name in TEXT_COLUMNS else float)

    def __len__(self) -> int:
        return sum(len(rows) for rows in self._rows.values())
