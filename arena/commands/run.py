"""``arena run``: the main job. Survey the table, plan every robot, drive them, report."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from arena.arguments import add_plugin_arguments, add_profile_argument, positive, seed, whole
from arena.backends import add_backend_arguments, backend_options
from arena.errors import UsageError
from arena.run_folders import check_empty_out
from run.backends import has_ground_truth
from run.folders import new_run_folder
from run.script import plan_and_start
from run.signals import EXIT_STATUS
from run.spec import OutputSpec, RunSpec
from stack.config.paths import DEFAULT_SCENARIO
from stack.runtime.pose_source import FEEDBACKS

if TYPE_CHECKING:
    from run.opening import Run
    from run.script import RunResult
    from stack.runtime.events import CrossingsFound
    from stack.runtime.mission import Mission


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
    spec = RunSpec(
        config=config,
        profile=args.profile,
        backend=args.backend,
        backend_options=options,
        seed=args.seed,
        feedback=args.feedback,
        controller=args.controller,
        safety=args.safety,
        output=OutputSpec(folder=out, rerun=args.rerun, record_every=args.record_every),
    )
    result = execute(spec, args.duration, progress=not args.no_progress)
    print("\n".join(outcome_lines(result)))
    if result.ended_by in EXIT_STATUS:
        return EXIT_STATUS[result.ended_by]
    return 0 if result.succeeded else 1


def execute(spec: RunSpec, duration_s: float, *, progress: bool = True) -> RunResult:
    """The run, printing where routes cross and who started, with a progress bar in
    simulated seconds; its results in its folder however it ends."""
    from tqdm import tqdm

    from run.opening import open_run
    from stack.runtime.events import CrossingsFound

    with open_run(spec) as run:
        run.mission.bus.subscribe(_print_crossings, CrossingsFound)

        def start(mission: Mission) -> list[int]:
            started = plan_and_start(mission)
            print(f"started robots {', '.join(map(str, started)) or 'none'}", flush=True)
            return started

        with tqdm(
            total=duration_s,
            disable=True if not progress else None,
            unit="sim s",
            bar_format="{l_bar}{bar}| {n:.0f}/{total:.0f} sim s [{elapsed}]",
        ) as bar:
            result = run.drive(duration_s, start=start, progress=lambda t_s: bar.update(t_s - bar.n))
        replay_on_the_twin(run, result)
        return result


def replay_on_the_twin(run: Run, result: RunResult) -> None:
    """A table run's replay on the twin it ran with, into its results, once its loop is over
    (:mod:`twin.replay_report`); a twin run has nothing to learn from its own."""
    from twin.replay_report import REPLAY_JSON, replay_table_run

    figures = replay_table_run(run, result)
    rmse_mm = None if figures is None else figures["open_loop"]["open_loop_position_rmse_mm"]
    if rmse_mm is not None:
        print(
            f"replayed on the twin, open loop: position RMSE {rmse_mm:.2f} mm over the robots' drives; "
            f"wrote {REPLAY_JSON}",
            flush=True,
        )


def _print_crossings(event: CrossingsFound) -> None:
    for crossing in event.crossings:
        how = "cross" if crossing.kind == "cross" else f"pass within {crossing.distance_m:.3f} m"
        print(
            f"routes of robots {crossing.robot_a} and {crossing.robot_b} {how} "
            f"at ({crossing.point_m[0]:.3f}, {crossing.point_m[1]:.3f}) m",
            flush=True,
        )


def outcome_lines(result: RunResult) -> list[str]:
    """What to tell the user: each robot that failed and why, a lost device, an error, and
    the run in one line."""
    lines = [f"robot {rid} failed: {reason}" for rid, reason in result.failures.items()]
    if result.lost is not None:
        lost = result.lost
        lines.append(f"{lost['what']} lost at {lost['t_s']:.2f} s: {lost['why']}")
    if result.error is not None and result.summary is not None:
        lines.append(
            f"the run stopped on an error: {result.summary['error']} "
            f"(the traceback is in {result.folder / 'error.txt' if result.folder else 'error.txt'})"
        )
    lines.append(f"{result.headline()}; wrote {result.folder}/")
    return lines
