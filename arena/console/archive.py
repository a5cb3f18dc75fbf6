"""A console mission's run: opened in a folder of its own, its recording, its results, and the
zip a browser downloads.

The loop's thread only takes snapshots (:class:`~stack.runtime.snapshot.MissionSnapshot`,
a fraction of a millisecond); one worker thread turns them into files (summary.json,
the CSVs, the plots) and archives. Downloads asked for while one is being built share
it: ten browsers at once cost one archive, and none of it the loop's time.
"""

from __future__ import annotations

import io
import logging
import threading
import time
import zipfile
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from typing import TYPE_CHECKING

from stack.runtime.events import RobotFinished

if TYPE_CHECKING:
    from arena.console.options import ConsoleOptions
    from run.opening import Run
    from stack.config.schema import ArenaConfig
    from stack.runtime.report import MissionReport
    from stack.runtime.snapshot import MissionSnapshot

log = logging.getLogger(__name__)


def open_console_run(options: ConsoleOptions, config: ArenaConfig) -> Run:
    """The run of a console mission on ``config``, in a fresh folder under ``options.out_root``.
    Raises :class:`~stack.runtime.backend.BackendUnavailable` when a device is missing."""
    from run.folders import new_run_folder
    from run.opening import open_run
    from run.spec import OutputSpec, RunSpec

    # The operator's plans run in the mission's planning process (plan_later), so the fleet
    # planner's own pool of workers would stand idle.
    return open_run(
        RunSpec(
            config=config,
            profile=options.profile,
            backend=options.backend,
            backend_options=options.backend_options,
            seed=options.backend_options.seed,
            planner_workers=1,
            controller=options.controller,
            safety=options.safety,
            output=OutputSpec(
                folder=new_run_folder(options.out_root, f"console-{config.scenario.name}"),
                name=f"console {config.scenario.name}",
                plots=False,  # drawn by the console's results worker as robots finish
            ),
        )
    )


class ConsoleRun:
    """A console mission's run (:func:`run.opening.open_run`) and its folder: opened with the
    mission, closed with it."""

    def __init__(self, run: Run, on_plot: Callable[[int, int], None]) -> None:
        assert run.output is not None and run.folder is not None, "a console run writes its folder"
        self.opened = run
        spec = run.spec
        self.config, self.mission, self.seed, self.profile = spec.config, run.mission, spec.seed, spec.profile
        mission = run.mission
        self.out: Path = run.folder
        self.opened_wall = run.opened_wall_s
        self._on_plot = on_plot
        self.output = run.output
        mission.bus.subscribe(self._on_finished, RobotFinished)
        self._worker = ThreadPoolExecutor(max_workers=1, thread_name_prefix="console-results")
        self._lock = threading.Lock()
        self._next_archive: Future | None = None
        """An archive asked for and not yet begun: later requests share it."""
        self.closed = False
        """Closed (:meth:`close`): its mission, backend and recording are."""

    def plot_path(self, robot_id: int) -> Path | None:
        path = self.out / f"robot_{robot_id}.png"
        return path if path.is_file() else None

    # ------------------------------------------------------- on the loop's thread
    def snapshot(self) -> tuple[MissionSnapshot, list]:
        """What the mission has done so far, and the positions logged (the loop's thread)."""
        self.output.flush()
        return self.mission.snapshot(), list(self.output.positions.positions)

    def archive_later(self, take_snapshot: Callable[[Callable[[], object]], Future]) -> Future:
        """A future of the run folder as a zip, results written first from a snapshot that
        ``take_snapshot`` has the loop's thread take; shared with any request not begun yet."""
        with self._lock:
            if self._next_archive is not None:
                return self._next_archive
            archive: Future = Future()
            self._next_archive = archive

        def taken(snapshot: Future) -> None:
            with self._lock:
                self._next_archive = None
            error = snapshot.exception()
            if error is not None:
                archive.set_exception(error)
                return
            mission, positions = snapshot.result()
            self._worker.submit(self._archive, mission, positions, archive)

        take_snapshot(self.snapshot).add_done_callback(taken)
        return archive

    def finish(self, report: MissionReport, ended_by: str) -> Future:
        """The mission's loop ended: write its results (on the worker); the future is done
        once they are on disk."""
        snapshot, positions = self.snapshot()
        return self._worker.submit(self._write, snapshot, positions, report, ended_by)

    def close(self) -> None:
        """Close the mission and the backend, wait for the results being written, then close
        the recording."""
        self.closed = True
        try:
            self.opened.release()
        finally:
            self._worker.shutdown(wait=True)
            self.opened.close()

    # --------------------------------------------------------------- on the worker
    def _write(
        self, snapshot: MissionSnapshot, positions: list, report: MissionReport, ended_by: str
    ) -> None:
        from run.results import PositionLog, summarise, write_results

        summary = summarise(
            self.config,
            snapshot,
            report,
            PositionLog(positions=positions),
            seed=self.seed,
            profile=self.profile,
        )
        summary["ended_by"] = ended_by
        write_results(self.out, self.config, snapshot, summary)
        if self.output.recording is not None:
            self.output.recording.flush()

    def _archive(self, snapshot: MissionSnapshot, positions: list, archive: Future) -> None:
        if not archive.set_running_or_notify_cancel():
            return
        try:
            report = snapshot.report(time.perf_counter() - self.opened_wall)
            self._write(
                snapshot, positions, report, "" if snapshot.lost is None else f"{snapshot.lost['what']} lost"
            )
            buffer = io.BytesIO()
            with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as zipped:
                for path in sorted(self.out.iterdir()):
                    zipped.write(path, f"{self.out.name}/{path.name}")
            archive.set_result(buffer.getvalue())
        except Exception as exc:  # the browser is told; the console goes on
            log.exception("console: the run's archive failed")
            archive.set_exception(exc)

    def _on_finished(self, event: RobotFinished) -> None:
        if event.reached:
            rows = self.mission.snapshot().records.rows(event.robot_id)
            self._worker.submit(self._plot, event.robot_id, rows)

    def _plot(self, robot_id: int, rows: list) -> None:
        from run.plot_data import draw_robot, robot_series
        from stack.runtime.records import RunRecords

        records = RunRecords()
        for row in rows:
            records.add(robot_id, row)
        draw_robot(self.out / f"robot_{robot_id}.png", robot_id, robot_series(records, robot_id))
        self._on_plot(robot_id, len(rows))
