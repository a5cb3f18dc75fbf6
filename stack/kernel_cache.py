"""Where builds of the compiled kernels are kept for an installed package, and loading one.

A wheel without the build inside (the pure wheel, for platforms no platform
wheel is made for) cannot run code when it is installed, so its first process
that needs the kernels starts one build in the background (``python -m
stack.kernel_build --cache``) into the user's cache and uses numba's JIT
meanwhile; the build takes about half a minute of one core, at a low
priority. The cache keeps one folder per kernel source digest and CPU
(:func:`cache_folder`): a build is never loaded on a CPU it was not made for,
nor from other source. A build that cannot be made (no C compiler, no
``numba.pycc``) leaves its reason in that folder (:data:`UNAVAILABLE`), so
later processes use the JIT without trying again; ``arena precompile`` tries
again and prints the reason.
"""

from __future__ import annotations

import hashlib
import importlib.machinery
import importlib.util
import logging
import os
import platform
import subprocess
import sys
from pathlib import Path
from types import ModuleType

log = logging.getLogger(__name__)

AOT_MODULE = "stack._aot_kernels"
"""The extension module every entry kernel is compiled into."""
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


def cached_module(digest: int) -> ModuleType | None:
    """The build in the cache for ``digest`` and this CPU, loaded; None when there is none or it
    does not load."""
    built = built_file(cache_folder(digest))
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


def built_file(folder: Path) -> Path | None:
    """The build of :data:`AOT_MODULE` in ``folder``, for this Python, if there is one."""
    name = AOT_MODULE.rsplit(".", 1)[1]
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
    if builder_running(folder / LOCK):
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


def builder_running(lock: Path) -> bool:
    """Whether the process whose id ``lock`` holds is alive."""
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
