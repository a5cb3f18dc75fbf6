"""A job's check in a process of its own while its run goes on: what a twin server does.

On the table the check must come first: a program that fails it never drives a robot. On the
twin nothing physical is at stake, and the run is a simulation under the same safety filter
and confinement, so the two go at once, on the machine's two cores: the job takes as long
as the longer of the two instead of both one after the other. A check that fails halts the
run at its next tick, and the job fails with the check's reason, as it would have before.
"""

from __future__ import annotations

import multiprocessing
import os
import threading
import traceback
from collections.abc import Callable
from multiprocessing.connection import Connection

from run.signals import Terminated

SHARED = ("lab.episode", "run.opening", "twin.backend", "stack.runtime.mission", "stack.config")
"""What the check and the run both import, imported once before the fork (a second of CPU
the two would otherwise each spend, on cores they share)."""
NICE = 10
"""The check yields the cores to the run (and the program's process, started from it, with
it): the run is the longer of the two, so the job ends when the run does, and the check
fills the time the run leaves a core idle."""


class CheckBeside:
    """``check()`` (the check's reason to fail, "" if it passed) in a forked process;
    ``on_verdict`` hears it as soon as it comes (in a thread of this process's)."""

    def __init__(self, check: Callable[[], str], on_verdict: Callable[[str], None]) -> None:
        import importlib

        for module in SHARED:
            importlib.import_module(module)
        context = multiprocessing.get_context("fork")
        self._receive, send = context.Pipe(duplex=False)
        self._process = context.Process(target=_checking, args=(check, send, os.getpid()), name="lab-check")
        self._process.start()
        send.close()
        self._verdict: str | None = None
        self._error = ""
        self._on_verdict = on_verdict
        self._thread = threading.Thread(target=self._wait, name="lab-check-verdict", daemon=True)
        self._thread.start()

    def _wait(self) -> None:
        try:
            kind, said = self._receive.recv()
        except EOFError:
            self._process.join()
            kind, said = (
                "error",
                f"the check's process ended without a verdict (exit code {self._process.exitcode})",
            )
        if kind == "verdict":
            self._verdict = said
            self._on_verdict(said)
        else:
            self._error = said
            self._on_verdict(f"the check could not be run: {said.strip().splitlines()[-1]}")

    def verdict(self) -> str:
        """The check's reason to fail ("" if it passed), once it has ended; an error of the
        check's own (not the program's) is raised with its traceback."""
        self._thread.join()
        self._process.join()
        if self._verdict is None:
            raise RuntimeError(f"the check failed on the lab's side:\n{self._error}")
        return self._verdict

    def stop(self) -> None:
        """SIGTERM to the check (it stops its program's process on the way out), and wait."""
        if self._process.is_alive():
            self._process.terminate()
        self._process.join()
        self._thread.join()


def _checking(check: Callable[[], str], send: Connection, job_pid: int) -> None:
    from run.signals import die_with

    die_with(job_pid)  # a check left behind its job would hold a core for nothing
    os.nice(NICE)
    try:
        send.send(("verdict", check()))
    except Terminated:
        raise SystemExit(143) from None
    except Exception:
        send.send(("error", traceback.format_exc()))
