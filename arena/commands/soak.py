"""``arena soak [SCENARIO]``: seeded twin episodes with faults injected, one JSON summary.

Each episode is a sweep cell of kind "soak" (:mod:`arena.sweep.cells.soak`):
the scenario with seed k's faults from ``configs/faults/PROFILE.toml`` (frame
drops and stalls, marker occlusions, radio loss and latency spikes, wheel slip,
battery sag), surveyed, planned and driven. The rows go to a sweep folder
(so ``--resume`` continues a soak that was stopped) and the summary counts
episodes, contacts, robots that reached their goals, each fault and how it
was handled, and crashes. Exit 0 when there were no crashes and no contacts,
every robot left blind stopped within its timeout and every robot was at rest
when its episode ended.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from arena.arguments import (
    add_profile_argument,
    add_ray_argument,
    add_safety_argument,
    positive,
    seed,
    sweep_options,
    whole,
)
from arena.errors import UsageError
from run.folders import write_text_atomically
from run.signals import EXIT_STATUS
from stack.config.paths import DEFAULT_SCENARIO

SUMMARY = "soak.json"


def configure(soak: argparse.ArgumentParser) -> None:
    soak.add_argument("scenario", nargs="?", default=DEFAULT_SCENARIO, help="scenario name or TOML file")
    soak.add_argument("--episodes", type=whole(1, 100_000), default=100, help="how many seeded episodes")
    soak.add_argument(
        "--faults", default="default", help="fault profile (configs/faults/: none, default, harsh)"
    )
    add_profile_argument(soak)
    add_safety_argument(soak)
    soak.add_argument(
        "--workers", type=whole(1, 1024), help="episodes at once (default: every core, or the Ray cluster's)"
    )
    add_ray_argument(soak)
    soak.add_argument("--seed", type=seed, default=0, help="the first episode's seed")
    soak.add_argument(
        "--speed", type=positive, default=0.04, help="the robots' cruising speed [m/s] (the soak's pace)"
    )
    soak.add_argument("--duration", type=positive, default=300.0, help="give up on an episode after [s]")
    soak.add_argument("--out", type=Path, help="output folder (default runs/soak-<scenario>-<timestamp>)")
    soak.add_argument("--resume", action="store_true", help="continue the soak in --out")
    soak.add_argument("--no-progress", action="store_true")
    soak.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from arena.soak.summary import soak_passed, soak_summary
    from arena.sweep.runner import run_sweep, sweep_folder
    from arena.sweep.spec import SpecError, SweepSettings, SweepSpec, load_spec
    from arena.sweep.version import code_version
    from stack.config import load_config

    # one line for a bad name, before any work
    config = load_config(args.scenario, profile=args.profile, faults=args.faults)
    spec = SweepSpec(
        sweep=SweepSettings(
            name="soak",
            description=(
                f"{args.episodes} episodes of {args.scenario} with the {args.faults!r} faults"
                + (f" and the {args.profile!r} profile" if args.profile else "")
                + (f", safety {args.safety}" if args.safety else "")
            ),
            cell="soak",
            feedback="camera",
            seeds=list(range(args.seed, args.seed + args.episodes)),
            duration_s=args.duration,
        ),
        grid={
            "scenario": [args.scenario],
            "faults": [args.faults],
            "profile": [args.profile or "none"],
            "control.pid.linear_speed_m_s": [args.speed],
            **({"safety.filter": [args.safety]} if args.safety else {}),
        },
    )
    try:
        loaded = load_spec(Path(f"<arena soak {args.scenario}>"), code_version(), spec)
    except SpecError as exc:
        raise UsageError(str(exc)) from None
    out = sweep_folder(args.out, args.resume, f"soak-{config.scenario.name}", "soak")
    started = time.perf_counter()
    outcome = run_sweep(loaded, out, **sweep_options(args))
    summary = soak_summary(
        outcome.rows,
        faults=args.faults,
        scenario=config.scenario.name,
        profile=args.profile,
        wall_s=time.perf_counter() - started,
    )
    summary.update(
        safety=args.safety or config.safety.filter,
        complete=outcome.ended_by == "finished",
        ended_by=outcome.ended_by,
        folder=str(out),
    )
    summary["passed"] = soak_passed(summary)
    text = json.dumps(summary, indent=2)
    write_text_atomically(out / SUMMARY, text + "\n")
    print(text)
    if outcome.ended_by in EXIT_STATUS:
        return EXIT_STATUS[outcome.ended_by]
    return 0 if summary["passed"] else 1
