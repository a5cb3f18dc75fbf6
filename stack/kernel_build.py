"""Building the compiled kernels of :mod:`stack.compiled` (``numba.pycc``).

Every entry of every kernel module (:mod:`stack.kernel_source`) becomes an
export of one extension module, :data:`stack.kernel_cache.AOT_MODULE`, which
also exports the digest of the source it was built from. Three callers build
it, each for its own CPU target:

- a checkout's ``make`` (``arena precompile``): beside the package, for this
  machine's CPU (``host``);
- an installed pure wheel, once, in the background: into the user's kernel
  cache (:mod:`stack.kernel_cache`), for this machine's CPU;
- the platform wheel's build hook (:mod:`build_hooks`): into the wheel, for
  the portable baseline of its platform (:func:`portable_cpu`), since the
  machine that builds a wheel is not the one that runs it.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import os
import platform
import sys
import tempfile
import warnings
from collections.abc import Sequence
from pathlib import Path

from stack import compiled, kernel_source
from stack.kernel_cache import AOT_MODULE, LOCK, UNAVAILABLE, builder_running, cache_folder
from stack.kernel_cache import CACHE_ENV as CACHE_ENV  # the sandbox's view of the cache
from stack.kernel_cache import cache_root as cache_root
from stack.kernel_source import in_checkout as in_checkout
from stack.kernel_source import package_folder as package_folder

log = logging.getLogger(__name__)

PORTABLE_CPUS = {"x86_64": "x86-64", "aarch64": "generic"}
"""LLVM's name for the oldest CPU a manylinux wheel of each machine runs on: x86-64 is the
baseline manylinux promises (SSE2, no later extension), ``generic`` on aarch64 is ARMv8-A."""
WHEEL_CPU_ENV = "MICROBOT_ARENA_WHEEL_CPU"
"""Set to an LLVM CPU name (``x86-64-v3``, ``znver3``) to build a platform wheel for that CPU
and newer ones only, for a fleet of known machines; a wheel so built fails on older CPUs."""


def portable_cpu(machine: str | None = None) -> str:
    """The CPU a platform wheel's kernels are built for: ``$MICROBOT_ARENA_WHEEL_CPU``, else
    the baseline of ``machine`` (this one's by default); ``generic`` for a machine not known."""
    if os.environ.get(WHEEL_CPU_ENV):
        return os.environ[WHEEL_CPU_ENV]
    return PORTABLE_CPUS.get(machine or platform.machine(), "generic")


def compile_ahead(target: Path, target_cpu: str = "host") -> Path:
    """Build :data:`AOT_MODULE` from every entry kernel into ``target`` for ``target_cpu`` (an
    LLVM CPU name; ``host`` is this machine's); returns its file. The build goes to a folder
    of its own and is then renamed into place, so that a process that has the old one loaded
    keeps it whole. Raises ImportError without ``numba.pycc`` and another exception where
    nothing can compile it."""
    os.environ[compiled.JIT_ONLY] = "1"  # the build compiles from the JIT's kernels ...
    os.environ[compiled.BUILDING] = "1"  # ... each afresh, none from numba's cache
    from numba.core.errors import NumbaPendingDeprecationWarning
    from numba.pycc import CC

    if compiled.aot_module() is not None:
        raise RuntimeError("the kernels are built in a process that has not loaded a build of them")
    for name in compiled.kernel_modules():
        importlib.import_module(name)
    module = AOT_MODULE.rsplit(".", 1)[1]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NumbaPendingDeprecationWarning)
        cc = CC(module)
    target.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=target, prefix=".build-") as build:
        cc.output_dir = build
        cc.target_cpu = target_cpu
        cc.verbose = False
        for name, (function, signature) in sorted(compiled.ENTRIES.items()):
            cc.export(name, signature)(function)
        cc.export("source_digest", "i8()")(_constant(compiled.source_digest()))
        cc.compile()
        built = next(Path(build).glob(f"{module}.*"))
        placed = target / built.name
        os.replace(built, placed)
    return placed


def _constant(value: int):  # noqa: ANN202  (a kernel for pycc)
    def source_digest() -> int:
        return value

    return source_digest


def build_into_cache() -> Path | None:
    """Build into this source's and CPU's cache folder, one builder at a time; returns the
    file, or None (with the reason left in the folder) when it cannot be built here."""
    folder = cache_folder(kernel_source.kernel_source().digest)
    folder.mkdir(parents=True, exist_ok=True)
    lock = folder / LOCK
    try:
        descriptor = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
    except FileExistsError:
        if builder_running(lock):
            log.info("another process is building the kernels into %s", folder)
            return None
        lock.unlink(missing_ok=True)
        descriptor = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
    try:
        os.write(descriptor, str(os.getpid()).encode())
        os.close(descriptor)
        try:
            return compile_ahead(folder)
        except Exception as exc:  # no compiler, no headers, no numba.pycc: the JIT serves
            (folder / UNAVAILABLE).write_text(f"{type(exc).__name__}: {exc}\n", encoding="utf-8")
            return None
    finally:
        lock.unlink(missing_ok=True)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m stack.kernel_build", description=__doc__)
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--cache", action="store_true", help="build into the user's kernel cache")
    where.add_argument("--out", type=Path, help="build into this folder (default: beside the package)")
    cpu = parser.add_mutually_exclusive_group()
    cpu.add_argument("--cpu", default="host", help="the LLVM CPU to build for (default: host)")
    cpu.add_argument("--portable", action="store_true", help="for the platform's baseline CPU (a wheel)")
    parser.add_argument("--nice", action="store_true", help="at the lowest priority")
    args = parser.parse_args(argv)
    if args.nice and hasattr(os, "nice"):
        os.nice(19)
    if args.cache:
        built = build_into_cache()
    else:
        target_cpu = portable_cpu() if args.portable else args.cpu
        built = compile_ahead(args.out or package_folder(), target_cpu=target_cpu)
    print(f"built {built}" if built is not None else "not built: see the cache folder's unavailable.txt")
    return 0 if built is not None else 1


if __name__ == "__main__":
    sys.exit(main())
