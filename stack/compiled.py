"""Compiled kernels: compiled ahead of time where they can be, numba's JIT otherwise.

A hot loop is written once, in numba's subset of Python, and marked
``@entry("signature")`` when Python calls it, ``@inner`` when only other
kernels do. A module that uses them is a kernel module: it is found in the
source (:mod:`stack.kernel_source`), and no list names it. Every entry is
compiled ahead of time (``numba.pycc``, :mod:`stack.kernel_build`) into one
extension module, :data:`AOT_MODULE`. A process that finds it, built from
the kernels' current source, takes each entry from it and never imports
numba: in a fresh process numba's import and its type system's set-up on the
first call cost about 0.6 s, more than the planning they serve.

Where the module is looked for, in order:

1. beside this file: a checkout's ``make`` builds it there for this machine's
   CPU, and the platform wheel ships it there, built for its platform's
   baseline CPU (:mod:`build_hooks`);
2. in the user's kernel cache (:func:`stack.kernel_cache.cache_folder`, one
   folder per source digest and CPU), where an installed pure wheel keeps it.

When neither has it, the kernels are numba's ``njit(cache=True)`` for this
process, and an installed package starts one build into the cache in the
background (:func:`stack.kernel_cache.start_background_build`), so the next
process finds it; where no compiler is found the build says why once and the
JIT stays. A checkout never builds in the background (``make`` does), and
``MICROBOT_ARENA_JIT=1`` in the environment means the JIT and no build.
"""

from __future__ import annotations

import functools
import importlib
import logging
import os
from collections.abc import Callable
from types import ModuleType
from typing import Any, TypeVar, cast

from stack import kernel_cache, kernel_source
from stack.kernel_cache import AOT_MODULE

log = logging.getLogger(__name__)

F = TypeVar("F", bound=Callable[..., Any])

JIT_ONLY = "MICROBOT_ARENA_JIT"
"""Set (to anything but "" or "0") to use numba's JIT even where the compiled module exists."""

BUILDING = "MICROBOT_ARENA_BUILDING"
"""Set by the build (:func:`stack.kernel_build.compile_ahead`): its kernels are compiled afresh,
never taken from numba's cache. numba keys a function's cache on that function's own file
alone, so a kernel calling an inner kernel of another file kept the old callee compiled into
it after that file changed, and a build linked a function no longer in the source."""

ENTRIES: dict[str, tuple[Callable[..., Any], str]] = {}
"""Export name -> (the Python function, its signature): what the build compiles."""


def export_name(function: Callable[..., Any]) -> str:
    return f"{function.__module__.replace('.', '_')}__{function.__name__}"


def kernel_modules() -> tuple[str, ...]:
    """The modules whose kernels are compiled ahead of time: every module of the project that
    marks a kernel (:mod:`stack.kernel_source`)."""
    return kernel_source.kernel_source().modules


def source_digest() -> int:
    """A digest of the kernel modules' source, as a positive int64 (the compiled module
    carries the one it was built from)."""
    return kernel_source.kernel_source().digest


@functools.cache
def aot_module() -> ModuleType | None:
    """The compiled module, when it exists, is wanted and matches the source; else None (and,
    for an installed package, a build into the user's cache is started for later processes)."""
    if os.environ.get(JIT_ONLY, "") not in ("", "0"):
        return None
    try:
        digest = source_digest()
    except kernel_source.KernelSourceError as exc:
        log.warning("%s: using numba's JIT", exc)
        return None
    found = find_build(digest)
    if found is not None:
        return found
    if kernel_source.in_checkout():
        if _import(AOT_MODULE) is not None:
            log.warning(
                "the compiled kernels are older than their source: using numba's JIT "
                "(run `make` or `arena precompile` to compile them again)"
            )
        return None
    kernel_cache.start_background_build(digest)
    return None


def find_build(digest: int) -> ModuleType | None:
    """A build of the kernels from source ``digest``, if there is one (none is started):
    beside this file, or, for an installed package, in the user's kernel cache."""
    beside = _import(AOT_MODULE)
    if beside is not None and beside.source_digest() == digest:
        return beside
    if kernel_source.in_checkout():
        return None
    return kernel_cache.cached_module(digest)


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

    return cast(F, numba.njit(cache=os.environ.get(BUILDING, "") in ("", "0"))(function))
