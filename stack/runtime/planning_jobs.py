"""Plans that run beside the loop, so that an operator's plan never stops the ticks.

The loop's thread starts a job with everything the plan needs taken as it
stands (the map with the other robots as discs, the start and goal, the
planner's settings). The job plans in a process of its own, forked from the
forkserver (:mod:`stack.worker_processes`), one job at a time in the order
they came, while the loop keeps ticking, sending wheel commands and answering
the operator. A thread of this process waits for it: it passes the tree as it
grows to ``progress``, and the outcome to ``deliver`` (the command surface's
queue of calls the loop runs between ticks), where the route is installed and
the job's future resolved, on the loop's thread.

Why a process, not a thread: the search holds Python's lock for a chunk of
iterations at a time, and every call the loop makes into a library that lets
go of the lock (pymunk's physics, OpenCV) then waits up to the interpreter's
switch interval to get it back. A 1.4-s plan on a thread let the twin's loop
tick 8 times (its largest gap 1.4 s; 400 ticks in 0.2 s alone).

A job can be cancelled: its process is ended at once and nothing is
installed.
"""

from __future__ import annotations

import logging
import os
import threading
import traceback
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from multiprocessing.connection import Connection
from typing import Any, Generic, TypeVar

import numpy as np

from stack.planning.result import PlanResult
from stack.planning.search import ProgressCallback, SearchProgress
from stack.runtime.fleet import CommandRefused
from stack.worker_processes import clean_context

log = logging.getLogger(__name__)

T = TypeVar("T")

Deliver = Callable[[Callable[[], Any]], Future]
"""Queue a call for the loop's thread (:meth:`stack.runtime.call_queue.CallQueue.put`)."""

Work = Callable[..., Any]
"""A module-level function (it is pickled into the planning process) taking its arguments and
``progress=`` (a :data:`~stack.planning.search.ProgressCallback`, or None)."""

PRELOAD = ["stack.planning.planner", "stack.planning.fleet"]
"""What the forkserver imports before it forks a planning process."""

NICENESS = 19
"""How far below the loop a planning process runs while the loop keeps the wall's time: on a
machine whose cores are all busy (two cores, a browser drawing the tree), the loop and the
radio's thread come first, so that the robots' commands keep arriving within their firmware's
watchdog. Beside a twin that ticks as fast as it can, nothing waits on a tick, and the plan
is what the operator waits for: there it runs at the loop's priority (a niced plan beside a
twin flat out, on two busy cores, took ten times as long)."""


@dataclass(eq=False)
class PlanJob(Generic[T]):
    robots: tuple[int, ...]
    """The robots the plan is for (one, or a fleet's)."""
    future: Future[T] = field(default_factory=Future)
    """The outcome once installed on the loop's thread, or the refusal (a cancelled job's
    says so)."""
    cancelled: threading.Event = field(default_factory=threading.Event)
    process: Any = None
    """The planning process while it runs."""


class PlanningJobs:
    def __init__(self, deliver: Deliver) -> None:
        self._deliver = deliver
        self.below_loop: Callable[[], bool] = lambda: True
        """Whether a plan started now runs below the loop's priority (:data:`NICENESS`); asked
        as each plan starts (the loop sets it: :meth:`MissionLoop.keeps_wall_time`)."""
        self._waiter = ThreadPoolExecutor(max_workers=1, thread_name_prefix="planner")
        self._jobs: list[PlanJob[Any]] = []
        """Queued or running, oldest first (added and removed on the loop's thread)."""
        self._lock = threading.Lock()
        """Between a job's process starting (the waiting thread) and its cancelling."""

    def prestart(self) -> None:
        """Start the forkserver now (it imports the planners, about a second of a core), so
        that the first plan an operator asks for does not pay for it while robots drive."""
        context = clean_context(preload=PRELOAD)
        process = context.Process(target=_nothing, name="planner-warm-up", daemon=True)
        process.start()
        process.join()

    def busy(self, robot_id: int) -> bool:
        """Whether a plan for this robot is queued or running."""
        return any(robot_id in job.robots for job in self._jobs)

    def start(
        self,
        robots: tuple[int, ...],
        work: Work,
        args: tuple[Any, ...],
        install: Callable[[T], None],
        progress: ProgressCallback | None = None,
    ) -> PlanJob[T]:
        """Run ``work(*args, progress=...)`` in a planning process; then, on the loop's thread,
        ``install(outcome)`` and resolve the job's future. ``work`` raising
        :class:`CommandRefused` refuses the job with its message; ``install`` may refuse too
        (the robot has moved on meanwhile)."""
        job: PlanJob[T] = PlanJob(robots)
        self._jobs.append(job)

        def run() -> None:
            try:
                outcome = self._run(job, work, args, progress)
            except Exception as exc:  # the job's outcome, whatever it is, goes to its future
                error = exc
                self._deliver(lambda: self._finish(job, None, error, install))
            else:
                self._deliver(lambda: self._finish(job, outcome, None, install))

        self._waiter.submit(run)
        return job

    def _run(
        self, job: PlanJob[T], work: Work, args: tuple[Any, ...], progress: ProgressCallback | None
    ) -> T:
        context = clean_context(preload=PRELOAD)
        ours, theirs = context.Pipe(duplex=False)
        with self._lock:
            if job.cancelled.is_set():
                raise CommandRefused("cancelled")
            job.process = context.Process(
                target=_plan_in_process,
                args=(theirs, work, args, progress is not None, NICENESS if self.below_loop() else 0),
                name="planner",
                daemon=True,
            )
            job.process.start()
        theirs.close()
        try:
            while True:
                try:
                    kind, payload = ours.recv()
                except EOFError:
                    raise CommandRefused("the planning process ended without an answer") from None
                if kind == "tree" and progress is not None:
                    progress(SearchProgress(**payload))
                elif kind == "done":
                    return payload
                elif kind == "refused":
                    raise CommandRefused(payload)
                elif kind == "failed":
                    raise RuntimeError(f"the plan failed: {payload}")
        finally:
            ours.close()
            job.process.join()

    def _finish(
        self, job: PlanJob[T], outcome: T | None, error: Exception | None, install: Callable[[T], None]
    ) -> None:
        self._jobs.remove(job)
        names = ", ".join(map(str, job.robots))
        if job.cancelled.is_set():
            job.future.set_exception(CommandRefused(f"robot {names}: the plan was cancelled"))
            return
        if error is not None:
            job.future.set_exception(error)
            return
        try:
            install(outcome)  # type: ignore[arg-type]
        except Exception as exc:
            job.future.set_exception(exc)
        else:
            job.future.set_result(outcome)  # type: ignore[arg-type]

    def cancel(self, robot_id: int) -> bool:
        """Cancel the plans for this robot (their processes end at once); whether there was one."""
        found = [job for job in self._jobs if robot_id in job.robots]
        for job in found:
            self._stop(job)
        return bool(found)

    def _stop(self, job: PlanJob[Any]) -> None:
        with self._lock:
            job.cancelled.set()
            if job.process is not None and job.process.is_alive():
                job.process.terminate()

    def close(self) -> None:
        """Cancel every job and wait for the waiting thread."""
        for job in self._jobs:
            self._stop(job)
        self._waiter.shutdown(wait=True, cancel_futures=True)
        for job in self._jobs:
            if not job.future.done():
                job.future.set_exception(CommandRefused("the mission closed before the plan ended"))
        self._jobs.clear()


def _nothing() -> None:
    """A process that only proves the forkserver is up."""


def _plan_in_process(
    out: Connection, work: Work, args: tuple[Any, ...], watched: bool, niceness: int
) -> None:
    """The planning process: the plan, its tree as it grows when ``watched``, its outcome,
    ``niceness`` below the loop's priority."""
    if niceness and hasattr(os, "nice"):
        os.nice(niceness)

    def show(tree: SearchProgress) -> None:
        out.send(
            (
                "tree",
                {
                    "iterations": tree.iterations,
                    "nodes": tree.nodes,
                    "max_nodes": tree.max_nodes,
                    "tree_nodes": np.array(tree.tree_nodes),
                    "tree_parents": np.array(tree.tree_parents),
                    "solved": tree.solved,
                    "elapsed_s": tree.elapsed_s,
                },
            )
        )

    try:
        outcome = work(*args, progress=show if watched else None)
    except CommandRefused as exc:
        out.send(("refused", str(exc)))
    except Exception:
        out.send(("failed", traceback.format_exc(limit=6)))
    else:
        if watched and isinstance(outcome, PlanResult):  # the whole tree, however short the plan
            show(
                SearchProgress(
                    iterations=outcome.iterations,
                    nodes=outcome.nodes,
                    max_nodes=outcome.nodes,
                    tree_nodes=outcome.tree_nodes,
                    tree_parents=outcome.tree_parents,
                    solved=outcome.solved,
                    elapsed_s=outcome.time_s,
                )
            )
        out.send(("done", outcome))
    finally:
        out.close()
