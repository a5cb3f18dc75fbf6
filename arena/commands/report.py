"""``arena report SWEEP_DIR``: the sweep's report (``report.md`` and its plots) from its table:
our figures beside the reference's, with the ratio, and which of its trends hold."""

from __future__ import annotations

import argparse
from pathlib import Path

from arena.errors import UsageError


def configure(report: argparse.ArgumentParser) -> None:
    report.add_argument("folder", type=Path, help="a sweep's output folder")
    report.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from arena.sweep.report import write_report
    from arena.sweep.spec import SpecError

    try:
        report = write_report(args.folder)
    except (SpecError, FileNotFoundError) as exc:
        raise UsageError(str(exc)) from None
    for result in report.findings:
        print(f"- {result.verdict}: {result.finding} ({result.evidence})")
    print(f"report: {report.path}")
    return 0
