"""The ``arena`` command: one entry point, a subcommand per job.

Only the chosen subcommand's module is imported (``arena --help`` imports
none), and each module imports its heavy libraries in the handler that uses
them, so asking for help or making a usage error costs about as much as
starting Python with numpy.

User mistakes (a bad config key, a missing file, a device that cannot be
opened, a survey that finds no table) end with one line on stderr and exit
status 2; nothing else is caught here.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys
from collections.abc import Sequence

from arena.errors import UsageError

COMMANDS: dict[str, tuple[str, str]] = {
    "twin": ("arena.commands.twin", "render or drive the digital twin"),
    "detect": ("arena.commands.detect", "robot poses and obstacle outlines from overhead images"),
    "calibrate": ("arena.commands.calibrate", "a printable ChArUco board for calibrating a camera's lens"),
    "plan": ("arena.commands.plan", "plan one route with RRT* or Informed RRT*"),
    "run": ("arena.commands.run", "survey, plan and drive every robot of a scenario; write the results"),
    "experiment": ("arena.commands.experiment", "reproduce the reference study's experiments in the twin"),
    "sweep": ("arena.commands.sweep", "many seeded cells over a grid of parameters, locally or on Ray"),
    "soak": (
        "arena.commands.soak",
        "seeded twin episodes with faults injected: contacts, stops, crashes, in one JSON summary",
    ),
    "report": ("arena.commands.report", "a sweep's report: its figures beside the reference's"),
    "sysid": (
        "arena.commands.sysid",
        "fit a robot's motor lag, dead band, latency and slip from a run's log",
    ),
    "lab": ("arena.commands.lab", "check a program on the twin before it runs on the table"),
    "hardware": ("arena.commands.hardware", "check the radio, or emulate the table for the hardware path"),
    "console": (
        "arena.commands.console",
        "the operator's web console: plan, drive, watch, on the twin or the table",
    ),
    "configs": (
        "arena.commands.configs",
        "the configs that ship (scenarios, profiles, sweeps), to list or copy",
    ),
    "precompile": (
        "arena.commands.precompile",
        "compile the kernels for this machine (done at installation or on first use otherwise)",
    ),
}
"""Subcommand -> (module with ``configure(parser)``, one line of help)."""


def build_parser(argv: Sequence[str] = ()) -> argparse.ArgumentParser:
    """The parser; the subcommand named in ``argv`` (if any) gets its full arguments."""
    parser = argparse.ArgumentParser(
        prog="arena", description="microbot-arena: a multi-robot testbed and its digital twin."
    )
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress details")
    parser.add_argument("--version", action=_Version, help="print the version and exit")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    chosen = next((a for a in argv if not a.startswith("-")), None)
    for name, (module, summary) in COMMANDS.items():
        sub = commands.add_parser(name, help=summary, description=summary)
        if name == chosen:
            importlib.import_module(module).configure(sub)
    return parser


class _Version(argparse.Action):
    """``--version``, read from the installed package's metadata (the one source: the
    project's ``pyproject.toml``) only when asked for."""

    def __init__(self, option_strings: Sequence[str], dest: str, help: str | None = None) -> None:
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS, help=help)

    def __call__(self, parser: argparse.ArgumentParser, *_: object) -> None:
        from importlib import metadata

        print(f"arena (microbot-arena) {metadata.version('microbot-arena')}")
        parser.exit()


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser(argv).parse_args(argv)
    logging.basicConfig(
        level=logging.INFO if args.verbose else logging.WARNING,
        format="%(levelname)s %(name)s: %(message)s",
    )
    from stack.config import ConfigError
    from stack.runtime.backend import BackendUnavailable
    from stack.runtime.errors import SurveyFailed

    try:
        return int(args.handler(args) or 0)
    except (ConfigError, UsageError, BackendUnavailable, SurveyFailed) as exc:
        print(f"arena: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
