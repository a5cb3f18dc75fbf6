"""Argument types for the ``arena`` command: every number is checked as argparse reads it
(finite, in range), so a mistake is one line and exit status 2 before any work starts."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from typing import Any


def finite(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text}")
    return value


def positive(text: str) -> float:
    value = finite(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text}")
    return value


def non_negative(text: str) -> float:
    value = finite(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected zero or more, got {text}")
    return value


def probability(text: str) -> float:
    value = finite(text)
    if not 0 <= value <= 1:
        raise argparse.ArgumentTypeError(f"expected a probability from 0 to 1, got {text}")
    return value


def whole(low: int, high: int, what: str = "") -> Callable[[str], int]:
    """A whole number from ``low`` to ``high``; ``what`` names it in the message."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"expected from {low:,} to {high:,}{what}, got {text}")
        return value

    return parse


port = whole(0, 65535, " (a TCP port; 0: any free one)")
seed = whole(0, 2**32 - 1, " (a seed)")


def add_profile_argument(parser: argparse.ArgumentParser) -> None:
    """``--profile NAME|FILE``: a partial config laid over the scenario, the same flag on every
    command that opens a camera or a mission (a shipped name, or a camera profile that
    ``arena calibrate camera --out`` wrote)."""
    from stack.config.paths import PROFILE_DIR

    shipped = ", ".join(sorted(p.stem for p in PROFILE_DIR.glob("*.toml")))
    parser.add_argument(
        "--profile",
        metavar="NAME|FILE",
        help=f"lay a profile over the scenario: a TOML file, or one of configs/profiles/ ({shipped})",
    )


def add_plugin_arguments(parser: argparse.ArgumentParser) -> None:
    """``--controller`` and ``--safety``: the registry entries a mission drives with, the same
    flags on every command that runs one (default: the config's)."""
    from stack.control.registry import CONTROLLERS

    parser.add_argument("--controller", choices=CONTROLLERS.names(), help="default: from the config")
    add_safety_argument(parser)


def add_safety_argument(parser: argparse.ArgumentParser) -> None:
    """``--safety NAME``: the safety filter by its registry name (default: the config's)."""
    from stack.safety.registry import SAFETY_FILTERS

    parser.add_argument(
        "--safety", choices=SAFETY_FILTERS.names(), help="safety filter (default: from the config)"
    )


def add_ray_argument(parser: argparse.ArgumentParser) -> None:
    """``--ray [ADDRESS]``: a sweep's cells (a soak's episodes) as Ray tasks."""
    parser.add_argument(
        "--ray",
        nargs="?",
        const="",
        metavar="ADDRESS",
        help="run the cells as Ray tasks: on a Ray started here, or on the cluster at ADDRESS",
    )


def sweep_options(args: argparse.Namespace) -> dict[str, Any]:
    """The keywords of :func:`arena.sweep.runner.run_sweep` that ``--ray``, ``--workers``,
    ``--resume`` and ``--no-progress`` give (``arena sweep``)."""
    return {
        "executor": "local" if args.ray is None else "ray",
        "address": args.ray or None,
        "workers": args.workers,
        "resume": args.resume,
        "progress": not args.no_progress,
    }
