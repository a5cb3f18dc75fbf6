"""A run's folder read back: its ``summary.json`` and its robots' logs (``robot_<id>.csv``, as
:mod:`run.results` writes them), with the radio's wheel frames where the run logged them, for
``arena sysid``, ``arena twin replay`` and ``arena twin fit``.

Each reader raises :class:`RunLogError`, one line naming the file and what is wrong with it.
"""

from __future__ import annotations

import csv
import json
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from run.wheel_frames import WHEEL_FRAMES_CSV, RobotFrames, read_wheel_frames

NEEDED = ("t_s", "x_m", "y_m", "heading_unwrapped_rad", "left_rpm", "right_rpm")
"""The columns of a robot's log a fit and a replay read."""


SETTLE_S = 0.5
"""A robot's drive goes on this long past its last wheel command that is not zero [s]: a few
wheel lags and pose latencies of any table this project models (each at most ~0.1 s)."""


@dataclass(frozen=True)
class RobotLog:
    """What a run logged of one robot, row by row (a run's ``robot_<id>.csv``)."""

    robot_id: int
    t_s: np.ndarray
    """(T,) each tick's time since the run started [s], non-decreasing."""
    pose: np.ndarray
    """(T, 3) x [m], y [m] and heading [rad] the stack saw at each tick."""
    wheel_rpm: np.ndarray
    """(T, 2) left and right wheel speeds it sent at each tick [RPM]."""
    frames: RobotFrames | None = None
    """The wheel frames the robot's module acknowledged, as the radio sent them (None: the run
    did not log them)."""

    def __post_init__(self) -> None:
        t = np.asarray(self.t_s, dtype=float)
        rows = len(t)
        if t.ndim != 1 or rows == 0:
            raise ValueError(f"robot {self.robot_id}: no rows")
        if np.shape(self.pose) != (rows, 3) or np.shape(self.wheel_rpm) != (rows, 2):
            raise ValueError(
                f"robot {self.robot_id}: {rows} times, poses of shape {np.shape(self.pose)}, wheel "
                f"commands of shape {np.shape(self.wheel_rpm)}: expected ({rows}, 3) and ({rows}, 2)"
            )
        for name, values in (("t_s", t), ("pose", self.pose), ("wheel_rpm", self.wheel_rpm)):
            if not np.all(np.isfinite(values)):
                raise ValueError(f"robot {self.robot_id}: {name} is not finite everywhere")
        back = np.flatnonzero(np.diff(t) < 0)
        if back.size:
            k = int(back[0]) + 1
            raise ValueError(
                f"robot {self.robot_id}: row {k + 1} goes back in time ({t[k]:g} s after {t[k - 1]:g} s)"
            )
        if self.frames is not None and self.frames.robot_id != self.robot_id:
            raise ValueError(f"robot {self.robot_id}: given robot {self.frames.robot_id}'s wheel frames")

    def drive_rows(self) -> np.ndarray:
        """Indices of the rows of the robot's drive (empty: it was never told to move)."""
        moving = np.flatnonzero(np.any(self.wheel_rpm != 0.0, axis=1))
        if moving.size == 0:
            return moving
        start_s, end_s = self.t_s[moving[0]], self.t_s[moving[-1]] + SETTLE_S
        return np.flatnonzero((self.t_s >= start_s) & (self.t_s <= end_s))

    def appeared_s(self) -> np.ndarray:
        """(T,) when each row's pose first appeared in the log: the tick its frame arrived."""
        changed = np.r_[True, np.any(np.diff(self.pose, axis=0) != 0.0, axis=1)]
        first = np.maximum.accumulate(np.where(changed, np.arange(len(self.t_s)), 0))
        return self.t_s[first]


class RunLogError(ValueError):
    """A run's folder or log cannot be read; the message names the file and why."""


def read_robot_csv(path: Path) -> dict[str, list[float]]:
    """The :data:`NEEDED` columns of a robot's log."""
    try:
        with path.open(newline="", encoding="utf-8") as handle:
            reader = csv.DictReader(handle)
            missing = [c for c in NEEDED if c not in (reader.fieldnames or [])]
            if missing:
                raise RunLogError(f"{path}: not a robot log: no column {', '.join(missing)}")
            columns: dict[str, list[float]] = {c: [] for c in NEEDED}
            for line, row in enumerate(reader, start=2):
                try:
                    for c in NEEDED:
                        columns[c].append(float(row[c]))
                except (TypeError, ValueError):
                    raise RunLogError(
                        f"{path}:{line}: not a number in the columns {', '.join(NEEDED)}"
                    ) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise RunLogError(f"{path}: cannot read the log: {exc}") from None
    return columns


def robot_csvs(paths: list[Path]) -> list[tuple[int | None, Path]]:
    """The logs named, a run folder standing for its ``robot_<id>.csv`` files; each with the
    robot's id where its name gives it."""
    logs: list[tuple[int | None, Path]] = []
    for path in paths:
        if path.is_dir():
            found = sorted(path.glob("robot_*.csv"), key=lambda p: _robot_id(p) or 0)
            if not found:
                raise RunLogError(f"{path}: a folder with no robot_<id>.csv: not a run's folder")
            logs += [(_robot_id(p), p) for p in found]
        else:
            logs.append((_robot_id(path), path))
    return logs


def _robot_id(path: Path) -> int | None:
    match = re.fullmatch(r"robot_(\d+)\.csv", path.name)
    return int(match.group(1)) if match else None


def read_summary(folder: Path) -> dict:
    """A run folder's summary.json, with the scenario and seed a replay needs."""
    if not folder.is_dir():
        raise RunLogError(f"{folder}: not a folder: give a run's folder (arena run --out)")
    path = folder / "summary.json"
    try:
        summary = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise RunLogError(f"{folder}: no summary.json: not a run's folder") from None
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise RunLogError(f"{path}: cannot read the run's summary: {exc}") from None
    if not isinstance(summary, dict):
        raise RunLogError(f"{path}: not a run's summary: expected a JSON object")
    if not isinstance(summary.get("scenario"), str) or not isinstance(summary.get("seed"), int):
        raise RunLogError(f"{path}: not a run's summary: no scenario name or seed")
    return summary


def read_robot_logs(folder: Path) -> list[RobotLog]:
    """Each robot_<id>.csv of the folder, with the radio's wheel frames where the run logged
    them (:data:`run.wheel_frames.WHEEL_FRAMES_CSV`)."""
    frames = None
    if (folder / WHEEL_FRAMES_CSV).is_file():
        try:
            frames = read_wheel_frames(folder / WHEEL_FRAMES_CSV)
        except (OSError, UnicodeDecodeError, ValueError) as exc:
            raise RunLogError(f"the run's wheel frames: {exc}") from None
    logs = []
    for robot_id, path in robot_csvs([folder]):
        assert robot_id is not None, "robot_csvs names a folder's logs by their robot"
        columns = {name: np.array(values) for name, values in read_robot_csv(path).items()}
        try:
            logs.append(
                RobotLog(
                    robot_id,
                    columns["t_s"],
                    np.column_stack([columns["x_m"], columns["y_m"], columns["heading_unwrapped_rad"]]),
                    np.column_stack([columns["left_rpm"], columns["right_rpm"]]),
                    None
                    if frames is None
                    else frames.get(robot_id, RobotFrames(robot_id, np.zeros(0), np.zeros((0, 2)))),
                )
            )
        except ValueError as exc:
            raise RunLogError(f"{path}: {exc}") from None
    return logs
