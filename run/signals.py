"""How a long job ends on a signal: Ctrl-C and SIGTERM both end it in an orderly way, so the
job stops its robots or its workers and writes what it has."""

from __future__ import annotations

import contextlib
import ctypes
import os
import signal
import threading
from collections.abc import Iterator

EXIT_STATUS = {"coordinator lost": 3, "camera lost": 4, "error": 5, "interrupt": 130, "terminate": 143}
"""How a job that did not finish exits: a device it lost, an error of its own, or a signal
(128 + the signal's number, as shells do)."""


class Terminated(BaseException):
    """SIGTERM arrived: the job ends as an interrupt does, its results written. (A BaseException,
    as KeyboardInterrupt is, so that no library's "except Exception" swallows it.)"""


def _terminate(signum: int, frame: object) -> None:
    raise Terminated()


@contextlib.contextmanager
def sigterm_raises() -> Iterator[None]:
    """Inside the block, SIGTERM raises :class:`Terminated` (in the main thread; elsewhere a
    signal handler cannot be set and the block runs as it is)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


PR_SET_PDEATHSIG = 1


def die_with(parent_pid: int) -> None:
    """SIGTERM to this process when the one that started it dies (even by SIGKILL): a job
    orphaned by its server would drive on beside the one the restarted server runs in its
    place, and a check left behind its job would hold a core for nothing."""
    ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
    if os.getppid() != parent_pid:  # it died before the call
        raise SystemExit(143)
