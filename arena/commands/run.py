"""``arena run``: the main job. Survey the table, plan every robot, drive them, report."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from arena.arguments import add_plugin_arguments, add_profile_argument, positive, seed, whole
from arena.backends import add_backend_arguments, backend_options, has_ground_truth
from arena.errors import UsageError
from arena.run_folders import check_empty_out, new_run_folder
from stack.config.paths import DEFAULT_SCENARIO
from stack.runtime.pose_source import FEEDBACKS

if TYPE_CHECKING:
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
    from arena.mission_run import RunRequest
    from arena.mission_run import execute as execute_run

    request = RunRequest(
        backend=args.backend,
        feedback=args.feedback,
        controller=args.controller,
        safety=args.safety,
        rerun=args.rerun,
        record_every=args.record_every,
        duration_s=args.duration,
        progress=not args.no_progress,
        seed=args.seed,
        profile=args.profile,
    )
    outcome = execute_run(config, request, options, out)
    return outcome.status, outcome.lines
