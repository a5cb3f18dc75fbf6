"""``arena run``: the main job. Survey the table, plan every robot, drive them, report."""

from __future__ import annotations

import argparse
import time
import traceback
from pathlib import Path
from typing import TYPE_CHECKING

from arena.arguments import add_plugin_arguments, add_profile_argument, positive, seed, whole
from arena.backends import add_backend_arguments, backend_options, has_ground_truth
from arena.errors import UsageError
from arena.run_folders import check_empty_out, new_run_folder
from arena.signals import EXIT_STATUS, Terminated, sigterm_raises
from stack.config.paths import DEFAULT_SCENARIO
from stack.runtime.pose_source import FEEDBACKS

if TYPE_CHECKING:
    from arena.plot_worker import PlotWorker
    from stack.runtime.backend import BackendOptions


def configure(run: argparse.ArgumentParser) -> None:
    run.add_argument("scenario", nargs="?", default=DEFAULT_SCENARIO, help="name or TOML file")
    add_plugin_arguments(run)
    run.add_argument("--seed", type=seed, default=0)
    add_profile_argument(run)
    run.add_argument(
        "--out", type=Path, help="output folder, new or empty (default runs/<scenario>-<timestamp>)"
    )
    run.add_argument("--force", action="store_true", help="write into --out even if it holds files")
    run.add_argument(
        "--feedback",
        choices=FEEDBACKS,
        default="camera",
        help="camera: the stack sees only rendered frames; truth: the twin's poses (fast experiments)",
    )
    run.add_argument("--rerun", choices=("save", "serve", "off"), default="save", help="the rerun recording")
    add_backend_arguments(run)
    run.add_argument(
        "--duration", type=positive, default=600.0, help="give up after this much simulated time [s]"
    )
    run.add_argument(
        "--record-every",
        type=whole(1, 10_000),
        default=10,
        help="camera frames: log every k-th to the recording",
    )
    run.add_argument("--no-progress", action="store_true")
    run.set_defaults(handler=run_mission)


def run_mission(args: argparse.Namespace) -> int:
    if args.feedback == "truth" and not has_ground_truth(args.backend):
        raise UsageError(f"--feedback truth needs ground truth: the {args.backend} backend has none")
    options = backend_options(args)
    from stack.config import load_config

    config = load_config(args.scenario, profile=args.profile)
    if not config.scenario.robots:
        raise UsageError(f"scenario {config.scenario.name!r} has no robots to run")
    if args.out is None:
        out = new_run_folder(Path("runs"), config.scenario.name)
    else:
        out = args.out
        if not args.force:
            check_empty_out(out, "--force writes over them")
    status, lines = execute(config, args, options, out)
    print("\n".join(lines))
    return status


def execute(config, args: argparse.Namespace, options: BackendOptions, out: Path) -> tuple[int, list[str]]:
    """One mission with everything written to ``out``, however it ends; returns the exit status
    (0: every robot given a goal reached it with no contact) and the lines to print."""
    from arena.plot_worker import PlotWorker

    plots = PlotWorker()  # it imports matplotlib while the run sets up
    try:
        return _execute(config, args, options, out, plots)
    finally:
        plots.close()


def _execute(
    config, args: argparse.Namespace, options: BackendOptions, out: Path, plots: PlotWorker
) -> tuple[int, list[str]]:
    from tqdm import tqdm

    from arena.results import summarise, write_results
    from arena.wiring import MissionOptions, RunOutput, open_mission
    from stack.runtime.backend import BackendUnavailable
    from stack.runtime.errors import SurveyFailed
    from stack.runtime.events import RobotFinished

    wiring = MissionOptions(
        backend=args.backend,
        backend_options=options,
        feedback=args.feedback,
        controller=args.controller,
        safety=args.safety,
    )
    backend, mission = open_mission(config, wiring)
    out.mkdir(parents=True, exist_ok=True)
    ended_by = "finished"
    error = None
    wall = time.perf_counter()
    with sigterm_raises():
        try:
            output = RunOutput(
                out,
                config,
                mission,
                name=f"run {config.scenario.name}",
                rerun=args.rerun,
                frame_every=args.record_every,
            )
            recording = output.recording
            records = mission.records
            mission.bus.subscribe(lambda e: plots.robot(out, records, e.robot_id), RobotFinished)
            report = None
            try:
                mission.survey()
                if recording is not None:
                    recording.set_time(mission.clock.now())
                    recording.log_outlines("table/perceived_obstacles", mission.routes.obstacles)
                mission.commands.plan_all()
                for crossing in mission.routes.crossings:
                    how = "cross" if crossing.kind == "cross" else f"pass within {crossing.distance_m:.3f} m"
                    print(
                        f"routes of robots {crossing.robot_a} and {crossing.robot_b} {how} "
                        f"at ({crossing.point_m[0]:.3f}, {crossing.point_m[1]:.3f}) m",
                        flush=True,
                    )
                started = mission.commands.start_all()
                print(f"started robots {', '.join(map(str, started)) or 'none'}", flush=True)
                with tqdm(
                    total=args.duration,
                    disable=True if args.no_progress else None,
                    unit="sim s",
                    bar_format="{l_bar}{bar}| {n:.0f}/{total:.0f} sim s [{elapsed}]",
                ) as bar:
                    report = mission.run(args.duration, lambda t_s: bar.update(t_s - bar.n))
                ended_by = mission.ended_by
            except KeyboardInterrupt:
                ended_by = "interrupt"
            except Terminated:
                ended_by = "terminate"
            except (SurveyFailed, BackendUnavailable):
                raise  # no robot moved yet: one line and exit status 2 (arena.cli)
            except Exception:  # a fault of the stack's own: the run's results still go to disk
                ended_by = "error"
                error = traceback.format_exc()
            finally:
                mission.close()
            if report is None:  # interrupted: the figures of what was run
                if not mission.stops:  # before the loop began
                    mission.stop_robots()
                report = mission.report(time.perf_counter() - wall)
            snapshot = mission.snapshot()
        finally:
            backend.close()
    summary = summarise(config, snapshot, report, output.positions, seed=args.seed, profile=args.profile)
    summary["complete"] = ended_by in ("finished", "time ran out")
    summary["ended_by"] = ended_by
    summary["error"] = None if error is None else error.strip().splitlines()[-1]
    if error is not None:
        (out / "error.txt").write_text(error, encoding="utf-8")
    write_results(out, config, snapshot, summary, plots)
    output.close()
    fleet = summary["fleet"]
    contacts = fleet["contacts"] if isinstance(fleet["contacts"], list) else None
    asked = [r.id for r in config.scenario.robots if r.goal_xy_m is not None]
    reached = [rid for rid in asked if rid in report.robots and report.robots[rid].reached]
    simulated = " simulated" if backend.simulated_clock else ""
    lines = [
        f"robot {rid} failed: {slot.reason}"
        for rid, slot in mission.fleet.slots.items()
        if slot.reason and rid in asked and rid not in reached
    ]
    if summary["lost"] is not None:
        lost = summary["lost"]
        lines.append(f"{lost['what']} lost at {lost['t_s']:.2f} s: {lost['why']}")
    if error is not None:
        lines.append(
            f"the run stopped on an error: {summary['error']} (the traceback is in {out / 'error.txt'})"
        )
    lines.append(
        f"{config.scenario.name}: {len(reached)}/{len(asked)} robots reached their goals in "
        f"{report.duration_s:.1f} s{simulated} ({report.wall_s:.1f} s wall, "
        f"{report.real_time_factor:.1f}x real time), "
        f"{'no ground truth of contacts' if contacts is None else f'{len(contacts)} contacts'}, "
        f"closest robots {fleet['min_robot_distance_m']:.3f} m apart; "
        + ("" if summary["complete"] else f"ended by {ended_by}; ")
        + f"wrote {out}/"
    )
    if ended_by in EXIT_STATUS:
        return EXIT_STATUS[ended_by], lines
    return (0 if asked and len(reached) == len(asked) and not contacts else 1), lines
