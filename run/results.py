"""A run's results on disk: summary.json, one CSV per robot, the plots.

The summary puts the mission's report beside what only the backend knows
(the twin's true positions and contacts; on the table, the perceived poses
stand in and contacts are unknown).
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from run.folders import write_text_atomically
from stack.config.schema import ArenaConfig
from stack.geometry import obstacle_outline
from stack.metrics.run_metrics import min_pairwise_distance
from stack.occupancy import build_map
from stack.runtime.events import Ticked
from stack.runtime.records import COLUMNS
from stack.runtime.report import MissionReport
from stack.runtime.snapshot import MissionSnapshot

if TYPE_CHECKING:
    from run.plot_worker import PlotWorker


@dataclass
class PositionLog:
    """Robot positions every tick, for the fleet's figures: the backend's truth where it has
    one, else the poses the stack used."""

    truth: object = None
    positions: list[np.ndarray] = field(default_factory=list)

    def on_tick(self, event: Ticked) -> None:
        poses = self.truth() if callable(self.truth) else event.poses
        self.positions.append(np.asarray(poses)[:, :2].copy())


def _camera(config: ArenaConfig) -> dict:
    """The camera the stack was told of: its resolution and lens."""
    camera = config.camera
    (fx, fy), (cx, cy) = camera.focal_px(), camera.principal_point_px()
    return {
        "size_px": [camera.width_px, camera.height_px],
        "fx": fx,
        "fy": fy,
        "cx": cx,
        "cy": cy,
        "dist": [camera.k1, camera.k2, camera.p1, camera.p2, camera.k3],
    }


def summarise(
    config: ArenaConfig,
    snapshot: MissionSnapshot,
    report: MissionReport,
    positions: PositionLog,
    *,
    seed: int,
    profile: str | None = None,
) -> dict:
    """The run's ``summary.json``: what ran (scenario, profile, camera, plug-ins, backend), and
    how each robot and the fleet did."""
    true_map = build_map(
        [obstacle_outline(o) for o in config.scenario.obstacles],
        width_m=config.table.width_m,
        height_m=config.table.height_m,
        resolution_m=config.perception.grid_resolution_m,
        guard_m=0.0,
    )
    track = np.array(positions.positions)
    contacts = snapshot.contacts
    clearance = float(true_map.clearance_at(track.reshape(-1, 2)).min()) if len(track) else math.nan
    # the robots given a goal: each must reach it for the run to have reached them all
    asked = [r.id for r in config.scenario.robots if r.goal_xy_m is not None]
    return {
        "scenario": config.scenario.name,
        "profile": profile,
        "camera": _camera(config),
        "controller": snapshot.controller,
        "safety_filter": snapshot.safety_filter,
        "safety_counts": snapshot.safety_counts,
        "backend": snapshot.backend,
        "feedback": snapshot.feedback,
        "seed": seed,
        "duration_s": round(report.duration_s, 3),
        "wall_s": round(report.wall_s, 3),
        "real_time_factor": round(report.real_time_factor, 2),
        "iterations": report.iterations,
        "robots": {str(rid): r.as_json() for rid, r in report.robots.items()},
        "fleet": {
            "all_reached": bool(asked)
            and all(rid in report.robots and report.robots[rid].reached for rid in asked),
            "min_robot_distance_m": round(min_pairwise_distance(track), 4),
            "min_obstacle_clearance_m": round(clearance, 4),
            "contacts": contacts if contacts is not None else "unknown: no ground truth on the table",
            "real_time_factor": round(report.real_time_factor, 2),
            "wall_s": round(report.wall_s, 3),
        },
        "timing": report.timing,
        "lost": report.lost,
        "stops": {str(rid): stop for rid, stop in report.stops.items()},
        "holds": report.holds,
        "route_crossings": report.crossings,
    }


def write_results(
    out: Path, config: ArenaConfig, snapshot: MissionSnapshot, summary: dict, plots: PlotWorker | None = None
) -> None:
    """summary.json, one CSV per robot, and the plots: finished by ``plots`` (the worker the
    run started, :mod:`run.plot_worker`) while the CSVs are written here, or drawn here."""
    from run.plot_data import TablePlot, draw_robot, draw_table, robot_series

    text = json.dumps(_finite(summary), indent=2, allow_nan=False, default=_json_default)
    write_text_atomically(out / "summary.json", text)
    records = snapshot.records
    table = TablePlot.of(config, snapshot)
    if plots is not None:
        plots.finish(out, records, table)
    for rid in records.robots():
        with (out / f"robot_{rid}.csv").open("w", newline="") as handle:
            writer = csv.writer(handle)
            writer.writerow(COLUMNS)
            writer.writerows(_fmt(row.as_tuple()) for row in records.rows(rid))
    if plots is not None:
        plots.wait()
        return
    for rid in records.robots():
        draw_robot(out / f"robot_{rid}.png", rid, robot_series(records, rid))
    draw_table(out / "table.png", table)


def _finite(value: Any) -> Any:
    """The summary with every NaN or infinity as null: strict JSON, which every reader takes."""
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite(v) for v in value]
    if isinstance(value, float | np.floating) and not math.isfinite(value):
        return None
    return value


def _fmt(row: tuple) -> list:
    return [f"{v:.6g}" if isinstance(v, float | np.floating) else v for v in row]


def _json_default(value):
    if isinstance(value, np.floating | np.integer):
        return value.item()
    raise TypeError(f"cannot write {type(value).__name__} to JSON")
