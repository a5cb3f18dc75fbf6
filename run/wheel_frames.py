"""A table run's wheel frames on disk (``wheel_frames.csv``): each wheel frame its radio handed
to the coordinator, when, and whether the robot's module acknowledged it.

The robot's CSV logs the wheel speeds the stack wished for at each tick, at the tick's time: on
the table that is not when, nor whether, a robot got them. The tick's time is taken when its
frame arrived, before perception; the radio sends a round of frames one robot after another,
each waiting for its transmit status, and a wish still waiting when the next tick's comes is
replaced by it. On the emulated table (four robots, about 25 ms a frame) a robot got one wish
in three, up to a round (100 ms) after its tick. The replay (:mod:`twin.replay`) feeds the
twin these frames, as sent, when a run's folder has them.
"""

from __future__ import annotations

import csv
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np

WHEEL_FRAMES_CSV = "wheel_frames.csv"
COLUMNS = ("t_s", "robot_id", "seq", "left_rpm", "right_rpm", "delivered")


class SentFrame(Protocol):
    """What a radio that logs its wheel frames keeps of each (``hardware.xbee_radio.SentWheels``)."""

    @property
    def t_s(self) -> float: ...
    @property
    def robot_id(self) -> int: ...
    @property
    def seq(self) -> int: ...
    @property
    def left_rpm(self) -> float: ...
    @property
    def right_rpm(self) -> float: ...
    @property
    def delivered(self) -> bool: ...


@dataclass(frozen=True)
class RobotFrames:
    """The wheel frames one robot's module acknowledged, in the order they were sent."""

    robot_id: int
    t_s: np.ndarray
    """(F,) when each was handed to the coordinator [s since the run started]."""
    wheel_rpm: np.ndarray
    """(F, 2) left and right wheel speeds [RPM] (a stop: 0, 0)."""


def write_wheel_frames(path: Path, frames: Iterable[SentFrame], started_s: float) -> int:
    """Write ``frames`` (their times on the clock of ``started_s``, the run's start) to
    ``path``; returns how many."""
    count = 0
    with path.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(COLUMNS)
        for frame in frames:
            writer.writerow(
                [
                    f"{frame.t_s - started_s:.6f}",
                    frame.robot_id,
                    frame.seq,
                    f"{frame.left_rpm:.6g}",
                    f"{frame.right_rpm:.6g}",
                    int(frame.delivered),
                ]
            )
            count += 1
    return count


def read_wheel_frames(path: Path) -> dict[int, RobotFrames]:
    """Each robot's acknowledged frames of ``path``; ValueError naming the line and what is
    wrong with it."""
    rows: dict[int, list[tuple[float, float, float]]] = {}
    with path.open(newline="", encoding="utf-8") as handle:
        reader = csv.DictReader(handle)
        missing = [c for c in COLUMNS if c not in (reader.fieldnames or [])]
        if missing:
            raise ValueError(f"{path}: not a wheel frames log: no column {', '.join(missing)}")
        for line, row in enumerate(reader, start=2):
            try:
                t_s, rid = float(row["t_s"]), int(row["robot_id"])
                left, right, delivered = (
                    float(row["left_rpm"]),
                    float(row["right_rpm"]),
                    int(row["delivered"]),
                )
            except (TypeError, ValueError):
                raise ValueError(f"{path}:{line}: not a number in the columns {', '.join(COLUMNS)}") from None
            if not all(np.isfinite((t_s, left, right))):
                raise ValueError(f"{path}:{line}: a time or wheel speed that is not finite")
            if delivered:
                rows.setdefault(rid, []).append((t_s, left, right))
    out = {}
    for rid, values in rows.items():
        table = np.array(values)
        if np.any(np.diff(table[:, 0]) < 0):
            raise ValueError(f"{path}: robot {rid}'s frames go back in time")
        out[rid] = RobotFrames(rid, table[:, 0], table[:, 1:])
    return out
