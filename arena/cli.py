"""The ``arena`` command: one entry point, a subcommand per job.

User mistakes (a bad config key, a missing file) end with one line on stderr
and exit status 2; nothing else is caught here.
"""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Sequence

from arena.commands import detect as detect_commands
from arena.commands import experiment as experiment_commands
from arena.commands import hardware as hardware_commands
from arena.commands import plan as plan_commands
from arena.commands import run as run_commands
from arena.commands import twin as twin_commands
from arena.errors import UsageError
from stack.config import ConfigError


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="arena", description="microbot-arena: a multi-robot testbed and its digital twin."
    )
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress details")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    twin_commands.register(commands)
    detect_commands.register(commands)
    plan_commands.register(commands)
    run_commands.register(commands)
    experiment_commands.register(commands)
    hardware_commands.register(commands)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=logging.INFO if args.verbose else logging.WARNING,
        format="%(levelname)s %(name)s: %(message)s",
    )
    try:
        return int(args.handler(args) or 0)
    except (ConfigError, UsageError) as exc:
        print(f"arena: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
