"""Compiled kernels: compiled ahead of time for this machine where they can be, numba's JIT
otherwise.

A hot loop is written once, in numba's subset of Python, and marked
``@entry("signature")`` when Python calls it, ``@inner`` when only other
kernels do. Every entry of :data:`KERNEL_MODULES` is compiled ahead of time
(``numba.pycc``, :mod:`stack.kernel_build`) into one extension module,
:data:`AOT_MODULE`, for this machine's CPU. A process that finds it, built
from the kernels' current source, takes each entry from it and never imports
numba: in a fresh process numba's import and its type system's set-up on the
first call cost about 0.6 s, more than the planning they serve.

Where the module is looked for, in order:

1. beside this file: a checkout's ``make`` builds it there;
2. in the user's kernel cache (:func:`stack.kernel_build.cache_folder`, one
   folder per source digest and CPU), where an installed wheel keeps it.

When neither has it, the kernels are numba's ``njit(cache=True)`` for this
process, and an installed package starts one build into the cache in the
background (:func:`stack.kernel_build.start_background_build`), so the next
process finds it; where no compiler is found the build says why once and the
JIT stays. A checkout never builds in the background (``make`` does), and
``MICROBOT_ARENA_JIT=1`` in the environment means the JIT and no build.
"""

from __future__ import annotations

import functools
import hashlib
import importlib
import importlib.util
import logging
import os
from collections.abc import Callable
from pathlib import Path
from types import ModuleType
from typing import Any, TypeVar, cast

log = logging.getLogger(__name__)

F = TypeVar("F", bound=Callable[..., Any])

AOT_MODULE = "stack._aot_kernels"
KERNEL_MODULES = (
    "stack.planning.collision",
    "stack.planning.tree",
    "stack.planning.postprocess",
    "stack.occupancy",
    "stack.perception.edges",
    "stack.safety.barrier_kernel",
    "twin.drive_kernel",
    "stack.perception.rays",
    "envs.observation",
)
"""The modules whose kernels are compiled ahead of time: the planners' whole path, the
per-frame marker work, the barrier filter, the twin's wheels and the environments'
observation (so that a run on the twin, a lab job's check and run, a trained policy's
process and a fresh environment import no numba)."""
JIT_ONLY = "MICROBOT_ARENA_JIT"
"""Set (to anything but "" or "0") to use numba's JIT even where the compiled module exists."""

ENTRIES: dict[str, tuple[Callable[..., Any], str]] = {}
"""Export name -> (the Python function, its signature): what the build compiles."""


def export_name(function: Callable[..., Any]) -> str:
    return f"{function.__module__.replace('.', '_')}__{function.__name__}"


def source_digest() -> int:
    """A digest of the kernel modules' source, as a positive int64 (the compiled module
    carries the one it was built from)."""
    digest = hashlib.sha256()
    for name in KERNEL_MODULES:
        spec = importlib.util.find_spec(name)
        assert spec is not None and spec.origin is not None, name
        digest.update(Path(spec.origin).read_bytes())
    return int.from_bytes(digest.digest()[:8], "little") >> 1


@functools.cache
def aot_module() -> ModuleType | None:
    """The compiled module, when it exists, is wanted and matches the source; else None (and,
    for an installed package, a build into the user's cache is started for later processes)."""
    if os.environ.get(JIT_ONLY, "") not in ("", "0"):
        return None
    from stack import kernel_build

    digest = source_digest()
    found = find_build(digest)
    if found is not None:
        return found
    if kernel_build.in_checkout():
        if _import(AOT_MODULE) is not None:
            log.warning(
                "the compiled kernels are older than their source: using numba's JIT "
                "(run `make` or `arena precompile` to compile them again)"
            )
        return None
    kernel_build.start_background_build(digest)
    return None


def find_build(digest: int) -> ModuleType | None:
    """A build of the kernels from source ``digest``, if there is one (none is started):
    beside this file, or, for an installed package, in the user's kernel cache."""
    from stack import kernel_build

    beside = _import(AOT_MODULE)
    if beside is not None and beside.source_digest() == digest:
        return beside
    if kernel_build.in_checkout():
        return None
    return kernel_build.cached_module(digest)


def _import(name: str) -> ModuleType | None:
    try:
        return importlib.import_module(name)
    except ImportError:
        return None


def entry(signature: str) -> Callable[[F], F]:
    """A kernel Python calls, with its numba signature (the types of the arguments the
    callers pass, and of the result)."""

    def mark(function: F) -> F:
        name = export_name(function)
        ENTRIES[name] = (function, signature)
        compiled = aot_module()
        if compiled is not None:
            return getattr(compiled, name)
        return _jit(function)

    return mark


def inner(function: F) -> F:
    """A kernel only other kernels call: compiled into them (a plain function where the
    compiled module serves every entry)."""
    return function if aot_module() is not None else _jit(function)


def _jit(function: F) -> F:
    import numba

    return cast(F, numba.njit(cache=True)(function))
