"""Every backend's command-line arguments (declared with the backend, in
:mod:`run.backends`): commands add them with :func:`add_backend_arguments` and get the options
with :func:`backend_options`; no command branches on a backend's name."""

from __future__ import annotations

import argparse

from arena.errors import UsageError
from run.backends import BACKEND_SPECS, BACKENDS
from stack.runtime.backend import BackendOptions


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
    return BackendOptions(seed=args.seed, devices={a.option: getattr(args, a.option) for a in spec.arguments})
