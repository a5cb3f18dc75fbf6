"""``arena lab refit``: the twin fitted to the table jobs a lab's server ran lately
(:func:`arena.commands.twin.run_fit` over their results), as the profile its table's
twin and runs take (``--profile``)."""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from arena.arguments import add_profile_argument, positive
from arena.errors import UsageError
from stack.config.paths import DEFAULT_SCENARIO

DAY_S = 86_400.0


def configure_refit(actions: argparse._SubParsersAction) -> None:
    refit = actions.add_parser(
        "refit",
        help="fit the twin to the table jobs of a lab server's last days; write the table's profile",
        description="fit the twin's wheels, wheel lag, dead band and pose latency to the runs of the "
        "table jobs a lab server ran lately (arena twin fit over their results)",
    )
    refit.add_argument("--state", type=Path, default=Path("lab-state"), help="the server's --state folder")
    refit.add_argument("--days", type=positive, default=7.0, help="the jobs of this many last days")
    refit.add_argument(
        "--out", type=Path, required=True, metavar="PROFILE", help="the profile to write (.toml)"
    )
    refit.add_argument(
        "--config",
        metavar="SCENARIO",
        default=DEFAULT_SCENARIO,
        help=f"a scenario with every robot of the table, name or TOML file (default {DEFAULT_SCENARIO})",
    )
    add_profile_argument(refit)
    refit.add_argument("--force", action="store_true", help="write over --out if it exists")
    refit.add_argument("--json", action="store_true", help="print the fit as one JSON object")
    refit.set_defaults(handler=run_refit)


def table_runs(state: Path, days: float, now_s: float | None = None) -> list[Path]:
    """The results of the jobs of ``state`` that ran on a physical table (its backend says so)
    within ``days``; a UsageError saying what the state holds where there are none."""
    from lab.job import results_folders
    from run.backends import BACKEND_SPECS

    if not (state / "jobs").is_dir():
        raise UsageError(f"--state {state}: not a lab server's state (no jobs folder)")
    since_s = (time.time() if now_s is None else now_s) - days * DAY_S
    runs, simulated, older = [], 0, 0
    for folder in results_folders(state):
        try:
            backend = json.loads((folder / "summary.json").read_text(encoding="utf-8")).get("backend")
        except (OSError, ValueError):
            continue
        spec = BACKEND_SPECS.get(str(backend))
        if spec is None or not spec.physical:
            simulated += 1
        elif (folder / "summary.json").stat().st_mtime < since_s:
            older += 1
        else:
            runs.append(folder)
    if not runs:
        raise UsageError(
            f"--state {state}: no job ran on the table in the last {days:g} days "
            f"({simulated} on the twin, {older} on the table before that)"
        )
    return runs


def run_refit(args: argparse.Namespace) -> int:
    from arena.commands.twin import run_fit

    runs = table_runs(args.state, args.days)
    fit = argparse.Namespace(
        runs=runs, out=args.out, config=args.config, profile=args.profile, force=args.force, json=args.json
    )
    return run_fit(fit)
