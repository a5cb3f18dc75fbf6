"""Per-iteration records of every robot, kept in memory as columns."""

from __future__ import annotations

from collections import defaultdict

import numpy as np

COLUMNS = (
    "t_s",
    "x_m",
    "y_m",
    "heading_rad",
    "heading_unwrapped_rad",
    "target_x_m",
    "target_y_m",
    "heading_setpoint_rad",
    "heading_error_rad",
    "position_error_m",
    "v_m_s",
    "w_rad_s",
    "left_rpm",
    "right_rpm",
    "state",
    "monitor",
)
"""What each control iteration records per robot (the CSV header)."""


class RunRecords:
    def __init__(self) -> None:
        self._rows: dict[int, list[tuple]] = defaultdict(list)

    def add(self, robot_id: int, row: tuple) -> None:
        self._rows[robot_id].append(row)

    def robots(self) -> list[int]:
        return sorted(self._rows)

    def rows(self, robot_id: int) -> list[tuple]:
        return self._rows[robot_id]

    def column(self, robot_id: int, name: str) -> np.ndarray:
        k = COLUMNS.index(name)
        values = [row[k] for row in self._rows[robot_id]]
        if name in ("state", "monitor"):
            return np.array(values, dtype=object)
        return np.array(values, dtype=float)

    def __len__(self) -> int:
        return sum(len(rows) for rows in self._rows.values())
