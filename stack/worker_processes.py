"""Where a process pool's workers come from: never a fork of a process with threads running.

A child forked while another thread of its parent held a lock (one of OpenCV's
worker threads, the console's web server) waits on that lock for good: a fleet
planner's worker forked that way hung the test suite once. Pools therefore take
their workers from a forkserver, a fresh single-threaded process that imports
``preload`` before it forks anyone, so workers start with those modules loaded.

The forkserver is one per process: it starts with the preload of the first pool
that uses it, and workers of later pools import what else they need
themselves. Where there is no forkserver, workers are spawned.
"""

from __future__ import annotations

import multiprocessing
from collections.abc import Sequence
from multiprocessing.context import ForkServerContext, SpawnContext


def clean_context(preload: Sequence[str] = ()) -> ForkServerContext | SpawnContext:
    """The context for a pool whose workers are forked from the forkserver (or spawned)."""
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("spawn")
    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload(list(preload))
    return context
