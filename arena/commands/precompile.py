"""``arena precompile``: compile the kernels for this machine (:mod:`arena.precompile`).

A checkout's ``make`` does this at installation; an installed package does it on first use
in the background. ``--check`` only says where this process would take its kernels from.
"""

from __future__ import annotations

import argparse


def configure(precompile: argparse.ArgumentParser) -> None:
    precompile.add_argument(
        "--check", action="store_true", help="only say where the kernels come from (compiled or the JIT)"
    )
    precompile.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from arena import precompile

    if args.check:
        print(precompile.kernels_source())
        return 0
    precompile.main()
    return 0
