"""``arena experiment controllers``: the reference study's controller comparison, in the twin.

It is the sweep ``configs/sweeps/controllers.toml`` (the heading PID at 4, 8 and 16
mm/s against the inverse-kinematics controller at k = 3, 5 and 7 on the maze
route) on one seed, or on the seeds asked for: the rows go to a sweep folder,
and the report says which of the reference's findings the twin reproduces.
"""

from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path
from typing import TYPE_CHECKING

from arena.arguments import add_profile_argument, positive, seed, whole
from arena.errors import UsageError
from run.folders import new_run_folder
from run.signals import EXIT_STATUS
from stack.runtime.pose_source import FEEDBACKS

if TYPE_CHECKING:
    from arena.sweep.report import SweepReport


def configure(experiment: argparse.ArgumentParser) -> None:
    sub = experiment.add_subparsers(dest="experiment", required=True, metavar="NAME")
    controllers = sub.add_parser(
        "controllers", help="heading PID at 4/8/16 mm/s against IK at k = 3/5/7 on the maze"
    )
    controllers.add_argument("--scenario", default="maze")
    controllers.add_argument("--feedback", choices=FEEDBACKS, default="truth")
    controllers.add_argument("--seed", type=seed, default=0, help="the first seed")
    controllers.add_argument(
        "--seeds", type=whole(1, 10_000), default=1, help="how many seeds, from --seed on"
    )
    controllers.add_argument("--duration", type=positive, default=1200.0, help="give up after this long [s]")
    controllers.add_argument("--workers", type=whole(1, 1024), help="cells at once (default: every core)")
    controllers.add_argument(
        "--out", type=Path, help="sweep folder (default runs/sweep-controllers-<timestamp>)"
    )
    add_profile_argument(controllers)
    controllers.add_argument(
        "--json", action="store_true", help="print the rows and the findings as one JSON object"
    )
    controllers.set_defaults(handler=run_controllers)


FIGURES = {
    "reached": "reached",
    "time_s": "time_s",
    "iterations": "iterations",
    "max_heading_error_deg": "max_heading_error_deg",
    "ise_heading": "ise_heading_deg2s",
    "ise_position": "ise_position_mm2s",
    "total_variation_rpm": "total_variation_rpm",
    "max_position_error_mm": "max_position_error_mm",
    "max_v_mm_s": "max_v_mm_s",
    "max_w_rad_s": "max_w_rad_s",
    "contacts": "contacts",
}
"""The JSON's names -> the sweep's figures (ISE of heading in deg^2 s, of position in mm^2 s)."""


def as_json(report: SweepReport) -> dict:
    """``{"rows": [{"controller", "speed_m_s" or "gain", figures...}], "findings": [{"finding",
    "reproduced", "evidence"}]}``; each figure is the mean over the seeds that ran."""
    rows = []
    for group in report.groups:
        controller = group.params["control.controller"]
        row: dict = {"controller": controller, "profile": group.params.get("profile", "none")}
        if controller == "pid":
            row["speed_m_s"] = group.params["control.pid.linear_speed_m_s"]
        else:
            row["gain"] = group.params["control.ik.gain"]
        for name, figure in FIGURES.items():
            values = group.values(figure)
            row[name] = statistics.fmean(values) if values else None
        row["seeds"] = len(group.rows)
        rows.append(row)
    findings = [
        {"finding": f.finding, "reproduced": f.reproduced, "verdict": f.verdict, "evidence": f.evidence}
        for f in report.findings
    ]
    return {"rows": rows, "findings": findings}


def run_controllers(args: argparse.Namespace) -> int:
    from arena.sweep.report import write_report
    from arena.sweep.runner import run_sweep
    from arena.sweep.spec import SpecError, load_spec, read_spec
    from arena.sweep.version import code_version
    from stack.config.paths import SWEEP_DIR

    path = SWEEP_DIR / "controllers.toml"
    spec = read_spec(path)
    spec = spec.model_copy(
        update={
            "sweep": spec.sweep.model_copy(
                update={
                    "feedback": args.feedback,
                    "seeds": list(range(args.seed, args.seed + args.seeds)),
                    "duration_s": args.duration,
                }
            ),
            "grid": {**spec.grid, "scenario": [args.scenario], "profile": [args.profile or "none"]},
        }
    )
    try:
        loaded = load_spec(path, code_version(), spec)
    except SpecError as exc:
        raise UsageError(str(exc)) from None
    out = args.out or new_run_folder(Path("runs"), "sweep-controllers")
    outcome = run_sweep(loaded, out, workers=args.workers, progress=False)
    report = write_report(out)
    if args.json:
        print(json.dumps(as_json(report), indent=2))
    else:
        print(report.path.read_text(encoding="utf-8"))
    if outcome.ended_by in EXIT_STATUS:
        return EXIT_STATUS[outcome.ended_by]
    reached = all(row.get("reached") for group in report.groups for row in group.rows)
    return 0 if reached and not outcome.failed else 1
