"""The backends, by the names ``arena run --backend`` and the console use, and what each says
of itself before it is opened.

Each backend is declared once here (:data:`BACKEND_SPECS`): the function that
opens it (``(config, BackendOptions) -> Backend``, :mod:`stack.runtime.backend`,
imported only when it is opened), the command-line arguments it takes, and
whether it has a ground truth. Commands add every backend's arguments with
:func:`add_backend_arguments` and get the options with
:func:`backend_options`; no command branches on a backend's name. What a
backend can do once open (a simulated clock to pace, obstacles to lay) the
:class:`~stack.runtime.backend.Backend` itself says.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from arena.errors import UsageError
from stack.registry import Registry
from stack.runtime.backend import BackendOptions

if TYPE_CHECKING:
    from stack.config.schema import ArenaConfig
    from stack.runtime.backend import Backend


@dataclass(frozen=True)
class BackendArgument:
    """A command-line argument of a backend's, filling one field of :class:`BackendOptions`."""

    flag: str
    option: str
    """The :class:`BackendOptions` field it fills."""
    metavar: str
    help: str


@dataclass(frozen=True)
class BackendSpec:
    opener: str
    """``"module:function"`` that opens it."""
    summary: str
    arguments: tuple[BackendArgument, ...] = ()
    """Its own arguments; each one it needs (no default)."""
    ground_truth: bool = False
    """It knows the true poses (state-feedback runs, contacts)."""


BACKEND_SPECS: dict[str, BackendSpec] = {
    "twin": BackendSpec("twin.backend:open_twin", "the digital twin", ground_truth=True),
    "hardware": BackendSpec(
        "hardware.backend:open_hardware",
        "the real table",
        (
            BackendArgument("--serial", "serial_port", "PORT", "the coordinator XBee's serial port"),
            BackendArgument(
                "--camera", "camera_source", "SOURCE", "camera index, device, file or stream URL"
            ),
        ),
    ),
}

BACKENDS: Registry[Callable[[ArenaConfig, BackendOptions], Backend]] = Registry(
    "backend", {name: spec.opener for name, spec in BACKEND_SPECS.items()}
)


def add_backend_arguments(parser: argparse.ArgumentParser) -> None:
    """``--backend`` and every backend's own arguments (their help says whose they are)."""
    described = "; ".join(f"{name}: {spec.summary}" for name, spec in BACKEND_SPECS.items())
    parser.add_argument("--backend", choices=BACKENDS.names(), default="twin", help=described)
    for name, spec in BACKEND_SPECS.items():
        for argument in spec.arguments:
            parser.add_argument(
                argument.flag, dest=argument.option, metavar=argument.metavar, help=f"{name}: {argument.help}"
            )


def backend_options(args: argparse.Namespace) -> BackendOptions:
    """The chosen backend's options from the parsed arguments; a :class:`UsageError` naming
    the arguments it needs and did not get, or the ones of another backend's it was given."""
    spec = BACKEND_SPECS[args.backend]
    missing = [a for a in spec.arguments if getattr(args, a.option, None) is None]
    if missing:
        needs = " and ".join(f"{a.flag} {a.metavar}" for a in spec.arguments)
        raise UsageError(f"--backend {args.backend} needs {needs}")
    foreign = [
        a.flag
        for name, other in BACKEND_SPECS.items()
        if name != args.backend
        for a in other.arguments
        if getattr(args, a.option, None) is not None and a not in spec.arguments
    ]
    if foreign:
        raise UsageError(f"{', '.join(foreign)}: not an argument of the {args.backend} backend")
    return BackendOptions(seed=args.seed, **{a.option: getattr(args, a.option) for a in spec.arguments})


def has_ground_truth(name: str) -> bool:
    return BACKEND_SPECS[name].ground_truth


def open_backend(name: str, config: ArenaConfig, options: BackendOptions | None = None) -> Backend:
    return BACKENDS.load(name)(config, options or BackendOptions())
