"""``arena sweep SPEC``: many seeded cells over a grid of parameters, in a local process pool or
on Ray; one table of rows (Parquet and CSV), the spec's plots and a Markdown report."""

from __future__ import annotations

import argparse
from pathlib import Path

from arena.arguments import add_ray_argument, sweep_options, whole
from arena.errors import UsageError
from run.signals import EXIT_STATUS


def configure(sweep: argparse.ArgumentParser) -> None:
    sweep.add_argument(
        "spec", help="a spec's TOML file, or the name of a shipped one (configs/sweeps/, `arena configs`)"
    )
    sweep.add_argument(
        "--workers", type=whole(1, 1024), help="cells at once (default: every core, or the Ray cluster's)"
    )
    add_ray_argument(sweep)
    sweep.add_argument("--out", type=Path, help="output folder (default runs/sweep-<name>-<timestamp>)")
    sweep.add_argument(
        "--resume", action="store_true", help="continue the sweep in --out: run the cells it lacks"
    )
    sweep.add_argument("--no-progress", action="store_true")
    sweep.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from arena.sweep.report import write_report
    from arena.sweep.runner import run_sweep, sweep_folder
    from arena.sweep.spec import SpecError, load_spec, resolve_spec
    from arena.sweep.version import code_version

    try:
        loaded = load_spec(resolve_spec(args.spec), code_version())
    except SpecError as exc:
        raise UsageError(str(exc)) from None
    name = loaded.spec.sweep.name
    out = sweep_folder(args.out, args.resume, f"sweep-{name}")
    where = (
        "Ray" + (f" at {args.ray}" if args.ray else " (started here)")
        if args.ray is not None
        else "local pool"
    )
    print(f"sweep {name}: {len(loaded.cells)} {loaded.spec.sweep.cell} cells, {where} -> {out}", flush=True)
    outcome = run_sweep(loaded, out, **sweep_options(args))
    if outcome.where is not None:
        print(f"cells ran on {outcome.where}")
    print(
        f"{outcome.cells} cells: {outcome.ran} ran, {outcome.kept} kept from before, {outcome.failed} failed"
        + (
            f"; {outcome.superseded} rows of other code or spec moved to superseded.parquet"
            if outcome.superseded
            else ""
        )
    )
    if outcome.ran or outcome.kept:
        report = write_report(out)
        print(f"table: {out / 'results.parquet'} (and results.csv)")
        print(f"report: {report.path}")
    if outcome.ended_by in EXIT_STATUS:
        left = outcome.cells - outcome.ran - outcome.kept
        print(f"stopped by {outcome.ended_by}: {left} cells not run; --resume runs them")
        return EXIT_STATUS[outcome.ended_by]
    return 1 if outcome.failed else 0
