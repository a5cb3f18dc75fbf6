"""The one way to open a run: :func:`open_run` takes a :class:`~run.spec.RunSpec` and returns
a :class:`Run`, its backend opened, its mission built on it, its folder and recording open.

Every way in opens its runs here, so a run on the table or the twin, from the command line,
the page, a sweep's cell or a lab job, is put together the same way. :meth:`Run.drive` is the
start script they share (:mod:`run.script`); the console drives its own loop between the
operator's commands and uses the run for the rest.
"""

from __future__ import annotations

import dataclasses
import time
from typing import TYPE_CHECKING

from run.spec import RunSpec

if TYPE_CHECKING:
    from collections.abc import Callable
    from pathlib import Path

    from run.outputs import RunOutput
    from run.plot_worker import PlotWorker
    from run.script import RunResult
    from stack.runtime.backend import Backend
    from stack.runtime.mission import Mission


class Run:
    """An open run: its :attr:`backend`, its :attr:`mission`, and with an output its
    :attr:`folder`, recording and plots. Closing it closes them all, the backend last but
    for the recording (closing the radio stops the robots)."""

    def __init__(self, spec: RunSpec, backend: Backend, mission: Mission) -> None:
        self.spec = spec
        self.backend = backend
        self.mission = mission
        self.opened_wall_s = time.perf_counter()
        self.output: RunOutput | None = None
        self.plots: PlotWorker | None = None
        self._closed = False
        self._released = False

    @property
    def folder(self) -> Path | None:
        """The run's folder (None: the run writes nothing)."""
        return None if self.spec.output is None else self.spec.output.folder

    def drive(
        self,
        duration_s: float,
        *,
        start: Callable[[Mission], list[int]] | None = None,
        survey_frames: int | None = None,
        ends: tuple[type[Exception], ...] = (),
        progress: Callable[[float], None] | None = None,
        interrupts: str = "end",
    ) -> RunResult:
        """The start script (:func:`run.script.drive`): survey, start, drive until every robot
        is home, ``duration_s`` passes or the run is ended, and its results."""
        from run.script import drive, plan_and_start

        return drive(
            self,
            duration_s,
            start=start or plan_and_start,
            survey_frames=survey_frames,
            ends=ends,
            progress=progress,
            interrupts=interrupts,
        )

    def release(self) -> None:
        """Close the mission and the backend (closing the radio stops the robots), once; what
        writes the run stays open for its results."""
        if self._released:
            return
        self._released = True
        try:
            self.mission.close()
        finally:
            self.backend.close()

    def close(self) -> None:
        """The mission, the backend (its robots stopped), then what was writing the run."""
        if self._closed:
            return
        self._closed = True
        try:
            self.release()
        finally:
            if self.output is not None:
                self.output.close()
            if self.plots is not None:
                self.plots.close()

    def __enter__(self) -> Run:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def open_run(spec: RunSpec) -> Run:
    """Open the backend (:class:`~stack.runtime.backend.BackendUnavailable` naming what is
    missing), build the mission on it, and open the run's folder and recording; whatever was
    opened is closed again if a later part cannot be."""
    from run.backends import open_backend
    from stack.runtime.mission import Mission

    plots = _plot_worker(spec)  # it imports matplotlib while the run sets up
    try:
        options = dataclasses.replace(spec.backend_options, seed=spec.seed)
        backend = open_backend(spec.backend, spec.config, options)
        try:
            mission = Mission(
                spec.config,
                backend,
                feedback=spec.feedback,
                controller=spec.controller,
                safety=spec.safety,
                seed=spec.seed,
                planner_workers=spec.planner_workers,
            )
        except BaseException:
            backend.close()
            raise
        run = Run(spec, backend, mission)
        run.plots = plots
    except BaseException:
        if plots is not None:
            plots.close()
        raise
    if spec.output is not None:
        try:
            run.output = _open_output(run)
        except BaseException:
            run.close()
            raise
    return run


def _plot_worker(spec: RunSpec) -> PlotWorker | None:
    if spec.output is None or not spec.output.plots:
        return None
    from run.plot_worker import PlotWorker

    return PlotWorker()


def _open_output(run: Run) -> RunOutput:
    from run.outputs import RunOutput
    from stack.runtime.events import RobotFinished

    spec, mission = run.spec, run.mission
    out = spec.output
    assert out is not None
    out.folder.mkdir(parents=True, exist_ok=True)
    output = RunOutput(
        out.folder,
        spec.config,
        mission,
        run.backend.truth,
        name=out.name or f"run {spec.config.scenario.name}",
        rerun=out.rerun,
        frame_every=out.record_every,
        video=out.video,
        live=out.live,
    )
    plots = run.plots
    if plots is not None:
        mission.bus.subscribe(
            lambda e: plots.robot(out.folder, mission.snapshot().records, e.robot_id), RobotFinished
        )
    return output
