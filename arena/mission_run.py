"""One mission from survey to results on disk, however it ends: what ``arena run`` does, and
what a lab job does on its backend with a program driving.

The two differ only in who steers and how the robots get going: ``arena run`` plans every
robot's route (printing where routes cross) and starts them; a lab job aims each robot at
its goal for the program to find its way. :class:`RunRequest` says the rest.
"""

from __future__ import annotations

import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from arena.signals import EXIT_STATUS, Terminated, sigterm_raises

if TYPE_CHECKING:
    from arena.plot_worker import PlotWorker
    from stack.config.schema import ArenaConfig
    from stack.control.base import Steering
    from stack.runtime.backend import BackendOptions
    from stack.runtime.mission import Mission


@dataclass(frozen=True, kw_only=True)
class RunRequest:
    backend: str = "twin"
    feedback: str = "camera"
    controller: str | Steering | None = None
    safety: str | None = None
    rerun: str = "save"
    record_every: int = 10
    duration_s: float = 600.0
    progress: bool = True
    seed: int = 0
    profile: str | None = None
    video: bool = False
    """A video of the camera with perception's overlays (``camera.webm``)."""
    live: Path | None = None
    """A folder for the run's live view (:mod:`arena.live_view`), for a viewer elsewhere."""


def plan_and_start(mission: Mission) -> list[int]:
    """``arena run``'s way: every robot's route planned (where two cross is printed), then
    every routed robot started; returns their ids."""
    mission.commands.plan_all()
    for crossing in mission.routes.crossings:
        how = "cross" if crossing.kind == "cross" else f"pass within {crossing.distance_m:.3f} m"
        print(
            f"routes of robots {crossing.robot_a} and {crossing.robot_b} {how} "
            f"at ({crossing.point_m[0]:.3f}, {crossing.point_m[1]:.3f}) m",
            flush=True,
        )
    return mission.commands.start_all()


@dataclass
class RunOutcome:
    status: int
    """0: every robot given a goal reached it with no contact; else the run's exit status."""
    lines: list[str]
    """What to tell the user."""
    summary: dict


def execute(
    config: ArenaConfig,
    request: RunRequest,
    options: BackendOptions,
    out: Path,
    *,
    start: Callable[[Mission], list[int]] = plan_and_start,
    ends: tuple[type[Exception], ...] = (),
) -> RunOutcome:
    """One mission with everything written to ``out``, however it ends. ``start`` gets the
    robots going once the table is surveyed; an exception of ``ends`` raised by the loop ends
    the run as its own way of ending (its message is ``ended_by``), not as a fault."""
    from arena.plot_worker import PlotWorker

    plots = PlotWorker()  # it imports matplotlib while the run sets up
    try:
        return _execute(config, request, options, out, plots, start, ends)
    finally:
        plots.close()


def _execute(
    config: ArenaConfig,
    request: RunRequest,
    options: BackendOptions,
    out: Path,
    plots: PlotWorker,
    start: Callable[[Mission], list[int]],
    ends: tuple[type[Exception], ...],
) -> RunOutcome:
    from tqdm import tqdm

    from arena.results import summarise, write_results
    from arena.wiring import MissionOptions, RunOutput, open_mission
    from stack.runtime.backend import BackendUnavailable
    from stack.runtime.errors import SurveyFailed
    from stack.runtime.events import RobotFinished

    wiring = MissionOptions(
        backend=request.backend,
        backend_options=options,
        feedback=request.feedback,
        controller=request.controller,
        safety=request.safety,
    )
    backend, mission = open_mission(config, wiring)
    out.mkdir(parents=True, exist_ok=True)
    ended_by = "finished"
    error = None
    wall = time.perf_counter()
    with sigterm_raises():
        try:
            output = RunOutput(
                out,
                config,
                mission,
                name=f"run {config.scenario.name}",
                rerun=request.rerun,
                frame_every=request.record_every,
                video=request.video,
                live=request.live,
            )
            recording = output.recording
            records = mission.records
            mission.bus.subscribe(lambda e: plots.robot(out, records, e.robot_id), RobotFinished)
            report = None
            try:
                mission.survey()
                if recording is not None:
                    recording.set_time(mission.clock.now())
                    recording.log_outlines("table/perceived_obstacles", mission.routes.obstacles)
                started = start(mission)
                print(f"started robots {', '.join(map(str, started)) or 'none'}", flush=True)
                with tqdm(
                    total=request.duration_s,
                    disable=True if not request.progress else None,
                    unit="sim s",
                    bar_format="{l_bar}{bar}| {n:.0f}/{total:.0f} sim s [{elapsed}]",
                ) as bar:
                    report = mission.run(request.duration_s, lambda t_s: bar.update(t_s - bar.n))
                ended_by = mission.ended_by
            except KeyboardInterrupt:
                ended_by = "interrupt"
            except Terminated:
                ended_by = "terminate"
            except (SurveyFailed, BackendUnavailable):
                raise  # no robot moved yet: one line and exit status 2 (arena.cli)
            except ends as exc:
                ended_by = str(exc)
            except Exception:  # a fault of the stack's own: the run's results still go to disk
                ended_by = "error"
                error = traceback.format_exc()
            finally:
                mission.close()
            if report is None:  # interrupted: the figures of what was run
                if not mission.stops:  # before the loop began
                    mission.stop_robots()
                report = mission.report(time.perf_counter() - wall)
            snapshot = mission.snapshot()
        finally:
            backend.close()
    summary = summarise(
        config, snapshot, report, output.positions, seed=request.seed, profile=request.profile
    )
    summary["complete"] = ended_by in ("finished", "time ran out")
    summary["ended_by"] = ended_by
    summary["error"] = None if error is None else error.strip().splitlines()[-1]
    if error is not None:
        (out / "error.txt").write_text(error, encoding="utf-8")
    write_results(out, config, snapshot, summary, plots)
    output.close()
    fleet = summary["fleet"]
    contacts = fleet["contacts"] if isinstance(fleet["contacts"], list) else None
    asked = [r.id for r in config.scenario.robots if r.goal_xy_m is not None]
    reached = [rid for rid in asked if rid in report.robots and report.robots[rid].reached]
    simulated = " simulated" if backend.simulated_clock else ""
    lines = [
        f"robot {rid} failed: {slot.reason}"
        for rid, slot in mission.fleet.slots.items()
        if slot.reason and rid in asked and rid not in reached
    ]
    if summary["lost"] is not None:
        lost = summary["lost"]
        lines.append(f"{lost['what']} lost at {lost['t_s']:.2f} s: {lost['why']}")
    if error is not None:
        lines.append(
            f"the run stopped on an error: {summary['error']} (the traceback is in {out / 'error.txt'})"
        )
    lines.append(
        f"{config.scenario.name}: {len(reached)}/{len(asked)} robots reached their goals in "
        f"{report.duration_s:.1f} s{simulated} ({report.wall_s:.1f} s wall, "
        f"{report.real_time_factor:.1f}x real time), "
        f"{'no ground truth of contacts' if contacts is None else f'{len(contacts)} contacts'}, "
        f"closest robots {fleet['min_robot_distance_m']:.3f} m apart; "
        + ("" if summary["complete"] else f"ended by {ended_by}; ")
        + f"wrote {out}/"
    )
    if ended_by in EXIT_STATUS:
        return RunOutcome(EXIT_STATUS[ended_by], lines, summary)
    ok = asked and len(reached) == len(asked) and not contacts and summary["complete"]
    return RunOutcome(0 if ok else 1, lines, summary)
