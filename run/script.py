"""The start script every way in shares: survey the table, get the robots going, drive them
until they are home, the time runs out or something ends the run, and say how it went in a
typed :class:`RunResult`, with the run's results on disk when it has a folder.

Who steers and how the robots get going differ: ``arena run`` plans every robot's route and
starts them (:func:`plan_and_start`); a lab program's pilot aims each robot at its goal. A run
ends as its own way of ending on an interrupt, SIGTERM, a lost device, or an exception the
caller names (a lab program's failure); any other exception is a fault of the stack's, its
traceback kept, and the results are written all the same. A survey that fails (no robot moved
yet) is raised to the caller.
"""

from __future__ import annotations

import math
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

from run.signals import Terminated, sigterm_raises

if TYPE_CHECKING:
    from run.outputs import RunOutput
    from run.plot_worker import PlotWorker
    from run.spec import RunSpec
    from stack.runtime.backend import Backend
    from stack.runtime.mission import Mission
    from stack.runtime.report import MissionReport
    from stack.runtime.snapshot import MissionSnapshot

INTERRUPTS = ("end", "raise")
COMPLETE = ("finished", "time ran out")
"""Ways a run ends that are its own: every robot done, or the time it was given used."""


class OpenRun(Protocol):
    """What the script drives: an open run's parts (:class:`run.opening.Run`)."""

    spec: RunSpec
    backend: Backend
    mission: Mission
    output: RunOutput | None
    plots: PlotWorker | None

    @property
    def folder(self) -> Path | None: ...

    def release(self) -> None:
        """Close the mission and the backend, once."""
        ...


def plan_and_start(mission: Mission) -> list[int]:
    """``arena run``'s way: every robot's route planned, then every routed robot started;
    returns their ids (where routes cross the mission says in a ``CrossingsFound``)."""
    mission.commands.plan_all()
    return mission.commands.start_all()


class StackFault(RuntimeError):
    """A fault of the stack's own ended a run; the message is its traceback."""


@dataclass(frozen=True, kw_only=True)
class RunResult:
    """How a run went: what ended it, who was asked to go where and who got there."""

    scenario: str
    ended_by: str
    """"finished", "time ran out", "interrupt", "terminate", a lost device ("camera lost"),
    "error", or the message of the exception that ended it."""
    report: MissionReport
    snapshot: MissionSnapshot
    started: tuple[int, ...]
    """The robots the start got going."""
    asked: tuple[int, ...]
    """The robots given a goal."""
    reached: tuple[int, ...]
    """The robots of :attr:`asked` at their goals."""
    failures: dict[int, str]
    """Why each robot asked and not at its goal failed, where the mission knows."""
    simulated: bool
    """The backend's clock is simulated."""
    error: str | None = None
    """The traceback of a fault of the stack's own."""
    ending: Exception | None = None
    """The caller's exception that ended the run (one of ``ends``)."""
    sim_s: float = 0.0
    """Backend time from the start to the end (0 if the robots never started)."""
    summary: dict[str, Any] | None = None
    """What ``summary.json`` holds (runs with a folder)."""
    folder: Path | None = None

    @property
    def contacts(self) -> list[dict] | None:
        """Ground-truth contacts (None: the backend has no ground truth)."""
        return self.snapshot.contacts

    @property
    def lost(self) -> dict[str, Any] | None:
        """The device whose loss ended the run: what, when, why."""
        return self.report.lost

    def raise_fault(self) -> None:
        """Raise the stack's fault that ended the run, if one did (a cell that counts it as
        a crash)."""
        if self.error is not None:
            raise StackFault(self.error.strip())

    @property
    def complete(self) -> bool:
        return self.ended_by in COMPLETE

    @property
    def succeeded(self) -> bool:
        """Every robot given a goal reached it, with no contact, and the run ended as its own."""
        return bool(self.asked) and self.reached == self.asked and not self.contacts and self.complete

    def headline(self) -> str:
        """The run in one line: robots home, time, contacts, the closest pair, how it ended."""
        report = self.report
        simulated = " simulated" if self.simulated else ""
        contacts = (
            "no ground truth of contacts" if self.contacts is None else f"{len(self.contacts)} contacts"
        )
        closest = ""
        if self.summary is not None:
            distance = self.summary["fleet"]["min_robot_distance_m"]
            if distance is not None and math.isfinite(distance):
                closest = f", closest robots {distance:.3f} m apart"
        line = (
            f"{self.scenario}: {len(self.reached)}/{len(self.asked)} robots reached their goals in "
            f"{report.duration_s:.1f} s{simulated} ({report.wall_s:.1f} s wall, "
            f"{report.real_time_factor:.1f}x real time), {contacts}{closest}"
        )
        return line if self.complete else f"{line}; ended by {self.ended_by}"


def drive(
    run: OpenRun,
    duration_s: float,
    *,
    start: Callable[[Mission], list[int]],
    survey_frames: int | None = None,
    ends: tuple[type[Exception], ...] = (),
    progress: Callable[[float], None] | None = None,
    interrupts: str = "end",
) -> RunResult:
    """Survey, ``start``, drive for at most ``duration_s`` of backend time. A run with a
    folder closes its devices (its robots stopped) and then writes its results there; one
    with none leaves its backend open until the run is closed, for a caller that reads the
    twin on. ``interrupts``: "end" ends the run on Ctrl-C or SIGTERM as its own way of ending
    (``arena run``, a lab job: the caller gets the result); "raise" raises them to the caller
    once the robots are stopped (a batch of runs, a soak, a check, ends with them)."""
    if interrupts not in INTERRUPTS:
        raise ValueError(f"interrupts {interrupts!r}: expected one of {', '.join(INTERRUPTS)}")
    ending_signals: tuple[type[BaseException], ...] = (
        (KeyboardInterrupt, Terminated) if interrupts == "end" else ()
    )
    from stack.runtime.backend import BackendUnavailable
    from stack.runtime.errors import SurveyFailed

    mission = run.mission
    output = run.output
    ended_by, error, ending, report = "finished", None, None, None
    started: list[int] = []
    driving = False
    wall = time.perf_counter()
    with sigterm_raises():
        try:
            mission.survey() if survey_frames is None else mission.survey(survey_frames)
            if output is not None and output.recording is not None:
                output.recording.set_time(mission.clock.now())
                output.recording.log_outlines("table/perceived_obstacles", mission.snapshot().obstacles)
            started = start(mission)
            driving = True
            report = mission.run(duration_s, progress)
            ended_by = mission.clock.ended_by
        except ending_signals as exc:
            ended_by = "interrupt" if isinstance(exc, KeyboardInterrupt) else "terminate"
        except (SurveyFailed, BackendUnavailable):
            raise  # no robot moved yet: the caller says so
        except ends as exc:
            ended_by, ending = str(exc), exc
        except Exception:  # a fault of the stack's own: the run's results still go to disk
            ended_by, error = "error", traceback.format_exc()
        finally:
            mission.close()
        if report is None:  # ended before or inside the loop: the figures of what was run
            if not mission.snapshot().stops:  # before the loop began
                mission.stop_robots()
            report = mission.report(time.perf_counter() - wall)
        snapshot = mission.snapshot()
        sim_s = snapshot.duration_s if driving else 0.0
        backend = run.backend
        if output is not None:
            run.release()
    config = run.spec.config
    asked = tuple(r.id for r in config.scenario.robots if r.goal_xy_m is not None)
    reached = tuple(rid for rid in asked if rid in report.robots and report.robots[rid].reached)
    failures = {
        rid: slot.reason
        for rid, slot in snapshot.slots.items()
        if slot.reason and rid in asked and rid not in reached
    }
    summary = None
    if output is not None and run.folder is not None:
        summary = _write_results(run, snapshot, report, ended_by, error)
    return RunResult(
        scenario=config.scenario.name,
        ended_by=ended_by,
        report=report,
        snapshot=snapshot,
        started=tuple(started),
        asked=asked,
        reached=reached,
        failures=failures,
        simulated=backend.simulated_clock,
        error=error,
        ending=ending,
        sim_s=sim_s,
        summary=summary,
        folder=run.folder,
    )


def _write_results(
    run: OpenRun, snapshot: MissionSnapshot, report: MissionReport, ended_by: str, error: str | None
) -> dict[str, Any]:
    from run.results import summarise, write_results

    spec, output, folder = run.spec, run.output, run.folder
    assert output is not None and folder is not None
    summary = summarise(spec.config, snapshot, report, output.positions, seed=spec.seed, profile=spec.profile)
    summary["complete"] = ended_by in COMPLETE
    summary["ended_by"] = ended_by
    summary["error"] = None if error is None else error.strip().splitlines()[-1]
    if error is not None:
        (folder / "error.txt").write_text(error, encoding="utf-8")
    write_results(folder, spec.config, snapshot, summary, run.plots)
    return summary
