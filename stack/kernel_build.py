"""Building the compiled kernels of :mod:`stack.compiled` for this machine, and finding a build
in the user's kernel cache.

A checkout builds them beside :mod:`stack.compiled` at installation (``make``
runs ``arena precompile``). An installed wheel cannot run code when it is
installed, so its first process that needs them starts one build in the
background (``python -m stack.kernel_build``) into the user's cache and uses
numba's JIT meanwhile; the build takes about half a minute of one core, at a
low priority. The cache keeps one folder per kernel source digest and CPU
(:func:`cache_folder`): a build is never loaded on a CPU it was not made for,
nor from other source. A build that cannot be made (no C compiler, no
``numba.pycc``) leaves its reason in that folder (:data:`UNAVAILABLE`), so
later processes use the JIT without trying again; ``arena precompile`` tries
again and prints the reason.
"""

from __future__ import annotations

import argparse
import hashlib
import importlib
import importlib.machinery
import importlib.util
import logging
import os
import platform
import subprocess
import sys
import tempfile
import warnings
from collections.abc import Sequence
from pathlib import Path
from types import ModuleType

log = logging.getLogger(__name__)

CACHE_ENV = "MICROBOT_ARENA_CACHE"
"""Set to a folder to keep the kernel cache there instead of the user's cache folder."""
UNAVAILABLE = "unavailable.txt"
"""In a cache folder: why the kernels could not be built there (the JIT serves)."""
LOCK = "building.lock"
"""In a cache folder while a build runs: the builder's process id."""


def cache_root() -> Path:
    """``$MICROBOT_ARENA_CACHE``, else ``$XDG_CACHE_HOME/microbot-arena``, else
    ``~/.cache/microbot-arena``."""
    if os.environ.get(CACHE_ENV):
        return Path(os.environ[CACHE_ENV])
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "microbot-arena"


def cpu_tag() -> str:
    """The machine and a digest of its CPU's feature flags: a build for ``target_cpu="host"``
    runs only where these are the same."""
    flags = platform.processor()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as info:
            flags = next((line for line in info if line.startswith(("flags", "Features"))), flags)
    except OSError:
        pass
    return f"{platform.machine()}-{hashlib.sha256(flags.encode()).hexdigest()[:10]}"


def cache_folder(digest: int) -> Path:
    return cache_root() / "kernels" / f"{digest:016x}-{cpu_tag()}"


def package_folder() -> Path:
    """The folder of the ``stack`` package (where a checkout keeps its build)."""
    import stack

    return Path(stack.__file__).resolve().parent


def in_checkout() -> bool:
    """Whether the package runs from a checkout (its project file beside it), not an install."""
    return (package_folder().parent / "pyproject.toml").is_file()


def cached_module(digest: int) -> ModuleType | None:
    """The build in the cache for ``digest`` and this CPU, loaded; None when there is none or it
    does not load."""
    from stack.compiled import AOT_MODULE

    built = _built_file(cache_folder(digest), AOT_MODULE)
    if built is None:
        return None
    spec = importlib.util.spec_from_file_location(AOT_MODULE, built)
    if spec is None or spec.loader is None:
        return None
    module = importlib.util.module_from_spec(spec)
    try:
        spec.loader.exec_module(module)
    except ImportError as exc:  # built against other libraries: a new build replaces it
        log.warning("the cached kernels at %s do not load (%s): using numba's JIT", built, exc)
        return None
    if module.source_digest() != digest:
        return None
    sys.modules[AOT_MODULE] = module
    return module


def _built_file(folder: Path, module: str) -> Path | None:
    name = module.rsplit(".", 1)[1]
    for suffix in importlib.machinery.EXTENSION_SUFFIXES:
        if (folder / f"{name}{suffix}").is_file():
            return folder / f"{name}{suffix}"
    return None


def start_background_build(digest: int) -> None:
    """Start one low-priority build into the cache for ``digest`` unless one runs, one exists
    or an earlier one found that it cannot be made here."""
    folder = cache_folder(digest)
    unavailable = folder / UNAVAILABLE
    if unavailable.is_file():
        log.info("compiled kernels unavailable here (%s): numba's JIT", unavailable.read_text().strip())
        return
    if _builder_running(folder / LOCK):
        return
    folder.mkdir(parents=True, exist_ok=True)
    with open(folder / "build.log", "wb") as output:
        subprocess.Popen(
            [sys.executable, "-m", "stack.kernel_build", "--cache", "--nice"],
            stdin=subprocess.DEVNULL,
            stdout=output,
            stderr=subprocess.STDOUT,
            start_new_session=True,  # neither Ctrl-C nor the end of this process stops it
        )
    log.warning(
        "compiling the kernels for this machine in the background into %s (about 30 s); "
        "until then numba's JIT serves",
        folder,
    )


def _builder_running(lock: Path) -> bool:
    try:
        pid = int(lock.read_text())
    except (OSError, ValueError):
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def compile_ahead(target: Path) -> Path:
    """Build :data:`stack.compiled.AOT_MODULE` from every entry kernel into ``target``;
    returns its file. The build goes to a folder of its own and is then renamed into place,
    so that a process that has the old one loaded keeps it whole. Raises ImportError
    without ``numba.pycc`` and another exception where nothing can compile it."""
    os.environ["MICROBOT_ARENA_JIT"] = "1"  # the build compiles from the JIT's kernels
    from numba.core.errors import NumbaPendingDeprecationWarning
    from numba.pycc import CC

    from stack import compiled

    if compiled.aot_module() is not None:
        raise RuntimeError("the kernels are built in a process that has not loaded a build of them")
    for name in compiled.KERNEL_MODULES:
        importlib.import_module(name)
    module = compiled.AOT_MODULE.rsplit(".", 1)[1]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NumbaPendingDeprecationWarning)
        cc = CC(module)
    target.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=target, prefix=".build-") as build:
        cc.output_dir = build
        cc.target_cpu = "host"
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
    from stack.compiled import source_digest

    folder = cache_folder(source_digest())
    folder.mkdir(parents=True, exist_ok=True)
    lock = folder / LOCK
    try:
        descriptor = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
    except FileExistsError:
        if _builder_running(lock):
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
    parser.add_argument("--cache", action="store_true", help="build into the user's kernel cache")
    parser.add_argument("--nice", action="store_true", help="at the lowest priority")
    args = parser.parse_args(argv)
    if args.nice and hasattr(os, "nice"):
        os.nice(19)
    built = build_into_cache() if args.cache else compile_ahead(package_folder())
    print(f"built {built}" if built is not None else "not built: see the cache folder's unavailable.txt")
    return 0 if built is not None else 1


if __name__ == "__main__":
    sys.exit(main())
