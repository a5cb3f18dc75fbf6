"""A replay's tracks to look at: the run's and the twin's over the table (a PNG, drawn as the
run's own plots are, :mod:`run.plots`), and both on one timeline in a rerun recording (as a
run's, :mod:`run.recording`). Imported by ``arena twin replay --plot/--rrd`` alone: it loads
matplotlib and rerun."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from run.run_logs import RobotLog
from stack.config.schema import ArenaConfig
from stack.geometry import obstacle_outline
from twin.replay import ReplayResult

RUN_ENTITY = "table/robots/run"
TWIN_ENTITY = "table/robots/twin"


def draw_overlay(path: Path, config: ArenaConfig, logs: Sequence[RobotLog], result: ReplayResult) -> None:
    """Each robot's track as the run saw it (solid) and the twin's replay of it (dashed), over
    the table and its obstacles, with each robot's position RMSE in the legend."""
    from run.plots import COLOURS, PNG, table_axes

    fig, ax = table_axes(config, [obstacle_outline(o) for o in config.scenario.obstacles])
    for k, log in enumerate(sorted(logs, key=lambda log: log.robot_id)):
        replay = result.robots[log.robot_id]
        color = COLOURS[k % len(COLOURS)]
        rmse = "never moved" if replay.position_rmse_mm is None else f"RMSE {replay.position_rmse_mm:.2f} mm"
        ax.plot(*log.pose[:, :2].T, color=color, lw=1.8, label=f"robot {log.robot_id} run")
        ax.plot(
            *replay.twin_pose[:, :2].T, "--", color=color, lw=1.2, label=f"robot {log.robot_id} twin ({rmse})"
        )
        ax.plot(*log.pose[0, :2], "o", color=color, ms=6)
    overall = "" if result.position_rmse_mm is None else f": position RMSE {result.position_rmse_mm:.2f} mm"
    ax.set_title(f"{config.scenario.name}: the run and its open-loop replay on the twin{overall}")
    ax.legend(loc="upper left", fontsize=7, ncols=2)
    fig.savefig(path, dpi=110, pil_kwargs=PNG)


def record_overlay(path: Path, config: ArenaConfig, logs: Sequence[RobotLog], result: ReplayResult) -> None:
    """A rerun recording of the table with the run's poses (``table/robots/run``) and the
    twin's (``table/robots/twin``) at each of the run's ticks, on the run's timeline, and each
    robot's position error over time (``errors/<id>``, mm)."""
    from run.recording import RunRecording

    recording = RunRecording(path, config, name=f"replay of {config.scenario.name}")
    try:
        ticks = np.unique(np.concatenate([log.t_s for log in logs]))
        tracks = {
            RUN_ENTITY: {log.robot_id: log.pose for log in logs},
            TWIN_ENTITY: {log.robot_id: result.robots[log.robot_id].twin_pose for log in logs},
        }
        for entity, poses in tracks.items():
            recording.send_poses(entity, ticks.tolist(), [_at(logs, poses, t_s) for t_s in ticks])
        for log in logs:
            error_mm = np.hypot(*(tracks[TWIN_ENTITY][log.robot_id][:, :2] - log.pose[:, :2]).T) * 1e3
            recording.send_series(f"errors/{log.robot_id}", log.t_s, error_mm[:, None])
    finally:
        recording.close()


def _at(logs: Sequence[RobotLog], poses: dict[int, np.ndarray], t_s: float) -> tuple[list[int], np.ndarray]:
    """The ids of the robots logged by ``t_s`` and each one's pose of its last row by then."""
    ids, rows = [], []
    for log in logs:
        k = int(np.searchsorted(log.t_s, t_s, side="right")) - 1
        if k >= 0:
            ids.append(log.robot_id)
            rows.append(poses[log.robot_id][k])
    return ids, np.array(rows).reshape(-1, 3)
