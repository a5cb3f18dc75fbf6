"""A table run's replay report, written into its results after its loop (``arena run --backend
hardware``, the lab's table jobs): the radio's wheel frames (``wheel_frames.csv``) and the
open-loop replay of the run on the twin the host ran (``replay.json``), so that every table
run says how far its twin was, and can be fitted to later (``arena twin fit``).

It takes the run's records from memory, not from its CSVs, and runs once the loop has ended:
nothing of it is on the loop's time.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from run.run_logs import RobotLog
from run.wheel_frames import WHEEL_FRAMES_CSV, RobotFrames, SentFrame, read_wheel_frames, write_wheel_frames
from stack.config.schema import ArenaConfig
from twin.replay import replay_open_loop

if TYPE_CHECKING:
    from run.opening import Run
    from run.script import RunResult

log = logging.getLogger(__name__)

REPLAY_JSON = "replay.json"


class Records(Protocol):
    """A run's records (:class:`stack.runtime.records.RunRecords`)."""

    def robots(self) -> list[int]: ...
    def column(self, robot_id: int, name: str) -> np.ndarray: ...


def robot_logs(records: Records, frames: dict[int, RobotFrames] | None = None) -> list[RobotLog]:
    """Each robot's log from a run's records, with its wheel frames where ``frames`` has them
    (a robot with none: none acknowledged)."""
    logs = []
    for rid in records.robots():
        columns = {
            name: records.column(rid, name).astype(float)
            for name in ("t_s", "x_m", "y_m", "heading_unwrapped_rad", "left_rpm", "right_rpm")
        }
        sent = None
        if frames is not None:
            sent = frames.get(rid, RobotFrames(rid, np.zeros(0), np.zeros((0, 2))))
        logs.append(
            RobotLog(
                rid,
                columns["t_s"],
                np.column_stack([columns["x_m"], columns["y_m"], columns["heading_unwrapped_rad"]]),
                np.column_stack([columns["left_rpm"], columns["right_rpm"]]),
                sent,
            )
        )
    return logs


def write_replay_report(
    folder: Path,
    config: ArenaConfig,
    records: Records,
    *,
    seed: int,
    sent: Iterable[SentFrame] | None,
    started_s: float,
) -> dict[str, Any] | None:
    """Write the radio's ``sent`` frames (None: a radio that keeps none) and the replay's
    figures into ``folder``; returns the figures (None: nothing to replay, or the replay
    could not run, which the log says: a run's results never fail for their report)."""
    frames = None
    if sent is not None:
        write_wheel_frames(folder / WHEEL_FRAMES_CSV, sent, started_s)
        frames = read_wheel_frames(folder / WHEEL_FRAMES_CSV)
    logs = robot_logs(records, frames)
    if not logs:
        return None
    try:
        result = replay_open_loop(config, logs, seed=seed)
    except ValueError as exc:
        log.warning("the run's replay on the twin could not run: %s", exc)
        return None
    figures = {
        "scenario": config.scenario.name,
        "as_sent": frames is not None,
        "open_loop": result.as_json(),
    }
    (folder / REPLAY_JSON).write_text(json.dumps(figures, indent=2), encoding="utf-8")
    return figures


def replay_table_run(run: Run, result: RunResult) -> dict[str, Any] | None:
    """A table run's report (:func:`write_replay_report`) into its folder, once its loop is
    over: the radio's frames where it keeps them (the XBee radio's ``sent_wheels``), the
    twin of the config the run ran (its profile the host's belief of the table). A run on
    the twin, or without a folder, has none (None)."""
    if result.simulated or result.folder is None:
        return None
    return write_replay_report(
        result.folder,
        run.spec.config,
        result.snapshot.records,
        seed=run.spec.seed,
        sent=getattr(run.backend.radio, "sent_wheels", None),
        started_s=run.mission.clock.started_s,
    )
