"""A run's folder read back: its ``summary.json`` and its robots' logs (``robot_<id>.csv``, as
:mod:`run.results` writes them), with the radio's wheel frames where the run logged them, for
``arena sysid``, ``arena twin replay`` and ``arena twin fit``.

Each reader raises :class:`RunLogError`, one line naming the file and what is wrong with it.
"""

from __future__ import annotations

import csv
import json
import re
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from twin.replay import RobotLog

NEEDED = ("t_s", "x_m", "y_m", "heading_unwrapped_rad", "left_rpm", "right_rpm")
"""The columns of a robot's log a fit and a replay read."""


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
    them (:data:`twin.wheel_frames.WHEEL_FRAMES_CSV`)."""
    import numpy as np

    from twin.replay import RobotLog
    from twin.wheel_frames import WHEEL_FRAMES_CSV, RobotFrames, read_wheel_frames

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
