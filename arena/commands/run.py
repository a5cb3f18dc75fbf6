"""``arena run``: the main job. Survey the table, plan every robot, drive them, report."""

from __future__ import annotations

import argparse
import csv
import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from arena.errors import UsageError
from arena.plots import plot_robot, plot_table
from arena.recording import RunRecording
from arena.twin_mission import twin_mission
from hardware.camera import CameraError, OpenCVCamera
from hardware.clock import RealClock
from hardware.xbee_radio import RadioError, XBeeRadio
from stack.config import DEFAULT_SCENARIO, ArenaConfig, load_config
from stack.geometry import obstacle_outline
from stack.metrics.run_metrics import min_pairwise_distance
from stack.perception.occupancy import build_map
from stack.runtime.mission import Mission, MissionReport
from stack.runtime.records import COLUMNS


def register(commands: argparse._SubParsersAction) -> None:
    run = commands.add_parser(
        "run", help="plan and drive every robot of a scenario on the twin; write the results"
    )
    run.add_argument("scenario", nargs="?", default=DEFAULT_SCENARIO, help="name or TOML file")
    run.add_argument("--controller", choices=("pid", "ik"), help="default: from the config")
    run.add_argument("--seed", type=int, default=0)
    run.add_argument("--out", type=Path, help="output folder (default runs/<timestamp>)")
    run.add_argument(
        "--feedback",
        choices=("camera", "truth"),
        default="camera",
        help="camera: the stack sees only rendered frames; truth: the twin's poses (fast experiments)",
    )
    run.add_argument("--rerun", choices=("save", "serve", "off"), default="save", help="the rerun recording")
    run.add_argument(
        "--backend", choices=("twin", "hardware"), default="twin", help="the twin, or the real devices"
    )
    run.add_argument("--serial", metavar="PORT", help="hardware: the coordinator XBee's serial port")
    run.add_argument("--camera", metavar="SOURCE", help="hardware: camera index, device, file or stream URL")
    run.add_argument(
        "--duration", type=float, default=600.0, help="give up after this much simulated time [s]"
    )
    run.add_argument(
        "--record-every", type=int, default=10, help="camera frames: log every k-th to the recording"
    )
    run.add_argument("--no-progress", action="store_true")
    run.set_defaults(handler=run_mission)


@dataclass
class TruthLog:
    """What only the twin knows, gathered for the report: true positions over the run."""

    positions: list[np.ndarray] = field(default_factory=list)


def run_mission(args: argparse.Namespace) -> int:
    if args.duration <= 0:
        raise UsageError(f"--duration must be positive, got {args.duration}")
    config = load_config(args.scenario)
    if not config.scenario.robots:
        raise UsageError(f"scenario {config.scenario.name!r} has no robots to run")
    out: Path = args.out or Path("runs") / time.strftime("%Y%m%d-%H%M%S")
    out.mkdir(parents=True, exist_ok=True)
    outcome = execute(config, args, out)
    print(outcome.summary_line)
    return 0 if outcome.ok else 1


@dataclass
class Outcome:
    ok: bool
    summary: dict
    summary_line: str
    report: MissionReport


def execute(config: ArenaConfig, args: argparse.Namespace, out: Path) -> Outcome:
    """One mission on the twin with everything written to ``out``."""
    recording = (
        RunRecording(out / "recording.rrd", config, name=f"run {config.scenario.name}", mode=args.rerun)
        if args.rerun != "off"
        else None
    )
    truth = TruthLog()
    ids = [r.id for r in config.scenario.robots]

    def on_tick(mission: Mission, frame, observation) -> None:
        # The twin's truth, for the report and the recording only: the stack never sees it.
        # On the table there is none: the perceived poses stand in for the report.
        true = truth_source() if truth_source is not None else mission.poses.copy()
        truth.positions.append(true[:, :2].copy())
        if recording is None:
            return
        now = mission.clock.now()
        recording.set_time(now)
        recording.log_poses(
            "table/robots/truth" if truth_source is not None else "table/robots/estimate", ids, true
        )
        if observation is not None:
            seen = sorted(observation.robots)
            if seen:
                poses = np.array([observation.robots[i].as_array() for i in seen])
                recording.log_poses("table/robots/seen", seen, poses)
        if frame is not None and frame.index % max(args.record_every, 1) == 0:
            recording.log_frame(frame.image)
        for rid in ids:
            rows = mission.records.rows(rid)
            if rows:
                row = rows[-1]
                recording.log_scalars(
                    f"robots/{rid}/heading_error_deg", [math.degrees(row[COLUMNS.index("heading_error_rad")])]
                )
                recording.log_scalars(
                    f"robots/{rid}/position_error_mm", [row[COLUMNS.index("position_error_m")] * 1e3]
                )
                recording.log_scalars(f"robots/{rid}/left_rpm", [row[COLUMNS.index("left_rpm")]])
                recording.log_scalars(f"robots/{rid}/right_rpm", [row[COLUMNS.index("right_rpm")]])

    devices = []
    if args.backend == "hardware":
        mission, devices = hardware_mission(config, args, on_tick)
        truth_source, contacts_source = None, None
    else:
        backend, mission = twin_mission(
            config, feedback=args.feedback, seed=args.seed, controller=args.controller, on_tick=on_tick
        )
        truth_source = backend.truth
        contacts_source = backend.world.contacts
    try:
        mission.survey()
        mission.plan_all()
        if recording is not None:
            recording.set_time(mission.clock.now())
            recording.log_outlines("table/perceived_obstacles", mission.obstacles)
            for rid, slot in mission.slots.items():
                if slot.plan is not None:
                    recording.log_route(f"table/routes/{rid}", slot.plan.route)
                    recording.log_tree(f"table/trees/{rid}", slot.plan.tree_nodes, slot.plan.tree_parents)
        for crossing in mission.crossings:
            how = "cross" if crossing.kind == "cross" else f"pass within {crossing.distance_m:.3f} m"
            print(
                f"routes of robots {crossing.robot_a} and {crossing.robot_b} {how} "
                f"at ({crossing.point_m[0]:.3f}, {crossing.point_m[1]:.3f}) m"
            )
        mission.start_all()
        bar = tqdm(
            total=args.duration,
            disable=True if args.no_progress else None,
            unit="sim s",
            bar_format="{l_bar}{bar}| {n:.0f}/{total:.0f} sim s [{elapsed}]",
        )

        def progress(t_s: float) -> None:
            bar.update(t_s - bar.n)

        report = mission.run(args.duration, progress)
        bar.close()
    finally:
        mission.close()
        for device in devices:
            device.close()

    true_map = build_map(
        [obstacle_outline(o) for o in config.scenario.obstacles],
        width_m=config.table.width_m,
        height_m=config.table.height_m,
        resolution_m=config.perception.grid_resolution_m,
        guard_m=0.0,
    )
    positions = np.array(truth.positions)
    contacts = [c.as_dict() for c in contacts_source.contacts] if contacts_source is not None else None
    min_distance = min_pairwise_distance(positions)
    clearance = float(true_map.clearance_at(positions.reshape(-1, 2)).min()) if len(positions) else math.nan
    summary = {
        "scenario": config.scenario.name,
        "controller": mission.controller_kind,
        "backend": args.backend,
        "feedback": args.feedback if args.backend == "twin" else "camera",
        "seed": args.seed,
        "duration_s": round(report.duration_s, 3),
        "iterations": report.iterations,
        "robots": {str(rid): data for rid, data in report.robots.items()},
        "fleet": {
            "all_reached": all(d["reached"] for d in report.robots.values()),
            "min_robot_distance_m": round(min_distance, 4),
            "min_obstacle_clearance_m": round(clearance, 4),
            "contacts": contacts if contacts is not None else "unknown: no ground truth on the table",
            "real_time_factor": round(report.fleet["real_time_factor"], 2),
            "wall_s": round(report.wall_s, 3),
        },
        "holds": report.holds,
        "route_crossings": report.crossings,
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=_json_default))
    for rid in mission.records.robots():
        with (out / f"robot_{rid}.csv").open("w", newline="") as handle:
            writer = csv.writer(handle)
            writer.writerow(COLUMNS)
            writer.writerows(_fmt(row) for row in mission.records.rows(rid))
        plot_robot(out / f"robot_{rid}.png", rid, mission.records)
    routes = {
        rid: s.first_plan.route
        for rid, s in mission.slots.items()
        if s.first_plan is not None and s.first_plan.solved
    }
    plot_table(out / "table.png", config, mission.obstacles, mission.occupancy, routes, mission.records)
    if recording is not None:
        recording.close()
    reached = sum(d["reached"] for d in report.robots.values())
    ok = reached == len(report.robots) and not contacts
    simulated = " simulated" if args.backend == "twin" else ""
    line = (
        f"{config.scenario.name}: {reached}/{len(report.robots)} robots reached their goals in "
        f"{report.duration_s:.1f} s{simulated} ({report.wall_s:.1f} s wall, "
        f"{report.fleet['real_time_factor']:.1f}x real time), "
        f"{'no ground truth of contacts' if contacts is None else f'{len(contacts)} contacts'}, "
        f"closest robots {min_distance:.3f} m apart; wrote {out}/"
    )
    return Outcome(ok=ok, summary=summary, summary_line=line, report=report)


def hardware_mission(config: ArenaConfig, args: argparse.Namespace, on_tick) -> tuple[Mission, list]:
    """The mission on the real devices: the camera URL or device, the coordinator's port."""
    if not args.serial or args.camera is None:
        raise UsageError("--backend hardware needs --serial PORT and --camera SOURCE")
    try:
        camera = OpenCVCamera(args.camera, config.camera)
    except CameraError as exc:
        raise UsageError(str(exc)) from None
    try:
        radio = XBeeRadio(args.serial, config.radio)
    except RadioError as exc:
        camera.close()
        raise UsageError(str(exc)) from None
    mission = Mission(
        config, camera, radio, RealClock(), controller=args.controller, seed=args.seed, on_tick=on_tick
    )
    return mission, [radio, camera]


def _fmt(row: tuple) -> list:
    return [f"{v:.6g}" if isinstance(v, float | np.floating) else v for v in row]


def _json_default(value):
    if isinstance(value, np.floating | np.integer):
        return value.item()
    if value == math.inf:
        return None
    raise TypeError(f"cannot write {type(value).__name__} to JSON")
