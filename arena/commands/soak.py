"""``arena soak [SCENARIO]``: seeded twin episodes with faults injected, one JSON summary.

Each episode is a cell of kind "soak" (:mod:`arena.sweep.cells.soak`): the
scenario with seed k's faults from ``configs/faults/PROFILE.toml`` (frame
drops and stalls, marker occlusions, radio loss and latency spikes, wheel slip,
battery sag), surveyed, planned and driven. Episodes run in a pool of processes
here, or with ``--ray ADDRESS`` as Ray tasks spread over a cluster's nodes
(:mod:`arena.soak.cluster`: a node that dies has its episodes run again
elsewhere). Each episode's row goes into the soak's folder as it comes back,
keyed by its seed (:mod:`arena.soak.record`), so ``--resume FOLDER`` carries a
soak on in another session: the seeds recorded are skipped, and the summary
counts every seed once. The summary counts episodes, contacts, robots that
reached their goals, each fault and how it was handled, and crashes. Exit 0
when there were no crashes and no contacts, every robot left blind stopped
within its timeout and every robot was at rest when its episode ended.
"""

from __future__ import annotations

import argparse
import json
import time
from collections import Counter
from pathlib import Path
from typing import Any

from arena.arguments import (
    add_profile_argument,
    add_ray_argument,
    add_safety_argument,
    positive,
    seed,
    whole,
)
from arena.errors import UsageError
from run.folders import write_text_atomically
from run.signals import EXIT_STATUS
from stack.config.paths import DEFAULT_SCENARIO

SUMMARY = "soak.json"


def configure(soak: argparse.ArgumentParser) -> None:
    # The settings default to None: a resumed soak takes them from its folder, and refuses
    # those given that differ.
    soak.add_argument("scenario", nargs="?", help=f"scenario name or TOML file (default {DEFAULT_SCENARIO})")
    soak.add_argument("--episodes", type=whole(1, 100_000), help="how many seeded episodes (default 100)")
    soak.add_argument(
        "--faults", help="fault profile (configs/faults/: none, default, harsh; default: default)"
    )
    add_profile_argument(soak)
    add_safety_argument(soak)
    soak.add_argument(
        "--workers", type=whole(1, 1024), help="episodes at once (default: every core, or the Ray cluster's)"
    )
    add_ray_argument(soak)
    soak.add_argument("--seed", type=seed, help="the first episode's seed (default 0)")
    soak.add_argument(
        "--speed", type=positive, help="the robots' cruising speed [m/s] (the soak's pace; default 0.04)"
    )
    soak.add_argument("--duration", type=positive, help="give up on an episode after [s] (default 300)")
    soak.add_argument("--out", type=Path, help="output folder (default runs/soak-<scenario>-<timestamp>)")
    soak.add_argument(
        "--resume",
        type=Path,
        metavar="SOAK_FOLDER",
        help="carry on the soak in this folder: its settings, the seeds it lacks (--episodes: more)",
    )
    soak.add_argument("--no-progress", action="store_true")
    soak.set_defaults(handler=run)


def _asked(args: argparse.Namespace) -> dict[str, Any]:
    """The soak's settings given on the command line, by name (None: not given)."""
    return {
        "scenario": args.scenario,
        "episodes": args.episodes,
        "first_seed": args.seed,
        "faults": args.faults,
        "profile": args.profile,
        "safety": args.safety,
        "speed_m_s": args.speed,
        "duration_s": args.duration,
    }


def run(args: argparse.Namespace) -> int:
    from arena.run_folders import check_empty_out
    from arena.soak.record import SoakRecord
    from arena.soak.runner import run_soak
    from arena.soak.settings import SoakSettings, resumed, settings_of_folder
    from arena.soak.summary import soak_passed, soak_summary
    from arena.sweep.spec import SPEC_COPY, SpecError, load_spec
    from arena.sweep.version import code_version
    from run.folders import new_run_folder
    from stack.config import load_config

    asked = _asked(args)
    try:
        if args.resume is not None:
            if args.out is not None:
                raise UsageError(f"--resume {args.resume} is where the soak goes on; drop --out")
            settings = resumed(settings_of_folder(args.resume), asked)
        else:
            given = {name: value for name, value in asked.items() if value is not None}
            settings = SoakSettings(**{"scenario": DEFAULT_SCENARIO, "episodes": 100, **given})
    except SpecError as exc:
        raise UsageError(str(exc)) from None
    # one line for a bad name, before any work
    config = load_config(settings.scenario, profile=settings.profile, faults=settings.faults)
    try:
        loaded = load_spec(Path(f"<arena soak {settings.scenario}>"), code_version(), settings.spec())
    except SpecError as exc:
        raise UsageError(str(exc)) from None
    if args.resume is not None:
        out = args.resume
    elif args.out is not None:
        check_empty_out(args.out, f"--resume {args.out} carries on the soak in it")
        out = args.out
    else:
        out = new_run_folder(Path("runs"), f"soak-{config.scenario.name}")
    out.mkdir(parents=True, exist_ok=True)
    write_text_atomically(out / SPEC_COPY, loaded.spec.model_dump_json(indent=2))
    record = SoakRecord(out, loaded.spec)
    if args.resume is not None:
        record.load()
    where: dict[str, Any] = (
        {"executor": "local"}
        if args.ray is None
        else {"executor": "ray", "address": args.ray or "started here", "nodes": None}
    )

    def executor() -> Any:
        if args.ray is None:
            from arena.sweep.executors import EXECUTORS

            return EXECUTORS.load("local")("soak", args.workers, None)
        from arena.soak.cluster import SoakCluster

        cluster = SoakCluster("soak", args.workers, args.ray or None)
        where["nodes"] = cluster.nodes
        return cluster

    started = time.perf_counter()
    outcome = run_soak(loaded, record, executor, progress=not args.no_progress)
    summary = soak_summary(
        outcome.rows,
        faults=settings.faults,
        scenario=config.scenario.name,
        profile=settings.profile,
        wall_s=time.perf_counter() - started,
    )
    recorded = {int(row["seed"]) for row in outcome.rows}
    summary.update(
        safety=settings.safety or config.safety.filter,
        seeds=[settings.seeds[0], settings.seeds[-1]],
        episodes_asked=settings.episodes,
        episodes_this_session=outcome.ran,
        episodes_recorded_before=outcome.kept,
        complete=outcome.ended_by == "finished" and recorded == set(settings.seeds),
        ended_by=outcome.ended_by,
        workers=outcome.workers,
        **where,
        episodes_wall_s=sum(row.get("wall_s") or 0.0 for row in outcome.rows),
        code_versions=dict(Counter(str(row["code_version"]) for row in outcome.rows).most_common()),
        folder=str(out),
    )
    summary["passed"] = soak_passed(summary)
    text = json.dumps(summary, indent=2)
    write_text_atomically(out / SUMMARY, text + "\n")
    print(text)
    if outcome.ended_by in EXIT_STATUS:
        return EXIT_STATUS[outcome.ended_by]
    return 0 if summary["passed"] else 1
