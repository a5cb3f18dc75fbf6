"""One lab job, in a process of its own: ``python -m lab.job STATE_DIR JOB_ID``.

The lab server starts one per job (so that a job over its time limit, or cancelled, can be
ended without touching the server) and it runs the job's two phases:

1. **checking**: ``arena lab check`` of the program on the twin (:func:`lab.check.check_program`);
   a program that fails it never reaches the backend, and the job fails with the first
   reason;
2. **running**: the program drives the robots on the server's backend in a run opened as
   ``arena run`` opens its own (:func:`run.opening.open_run`), with the safety filter on,
   and everything ``arena run`` writes goes to the job's results: summary.json, the CSVs,
   the plots, recording.rrd, a video of the camera (camera.webm), the program's output and
   the files it wrote.

On the table the run waits for the check (:func:`check_then_run`). On a backend with no real
robots (the twin: :func:`run.backends.is_physical`) the two go at once and a failed check
halts the run (:func:`check_beside_run`): nothing physical is at stake there, and the job
takes the longer of the two rather than both.

Each phase's start and the job's end are committed to the queue as they happen; SIGTERM
(a cancel, the time limit, the server's death) stops the robots and leaves the job's end to
the runner (cancelled, failed over its limit, or queued again).
"""

from __future__ import annotations

import json
import re
import shutil
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from lab.jobs import Job
from lab.queue import JobQueue
from lab.scenarios import JobScenario, shipped_name
from stack.config.paths import FAULTS_DIR

if TYPE_CHECKING:
    from lab.pilot import Halt
    from lab.server_settings import ServerSettings


@dataclass(frozen=True)
class JobOptions:
    """What a submission may choose; everything else is the server's."""

    episodes: int = 1
    duration_s: float = 60.0
    faults: str = "none"
    table: str | None = None
    """The table (a worker's ``--table``) the job must run on; None: any."""

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> JobOptions:
        unknown = set(data) - {"episodes", "duration_s", "faults", "table"}
        if unknown:
            raise ValueError(f"unknown job option(s): {', '.join(sorted(unknown))}")
        options = cls(**data)
        if not (isinstance(options.episodes, int) and 1 <= options.episodes <= 20):
            raise ValueError(f"episodes: {options.episodes!r}, expected 1 to 20")
        if not (isinstance(options.duration_s, int | float) and 0 < options.duration_s <= 600):
            raise ValueError(f"duration_s: {options.duration_s!r:.40}, expected more than 0 and at most 600")
        shipped_name(options.faults, FAULTS_DIR, "fault profile")  # a name, never a path
        if options.table is not None:
            table_name(options.table, "table")
        return options


TABLE_NAME = re.compile(r"[a-z0-9][a-z0-9_-]{0,39}")


def table_name(name: Any, what: str) -> str:
    """``name`` if it is a table's (or a worker's) name: lower-case letters, digits, ``-``
    and ``_``, at most 40; ValueError saying ``what`` was wrong otherwise."""
    if not (isinstance(name, str) and TABLE_NAME.fullmatch(name)):
        raise ValueError(
            f"{what}: {name!r:.50}, expected a name of lower-case letters, digits, - and _ (at most 40)"
        )
    return name


def job_folder(state: Path, job_id: str) -> Path:
    return state / "jobs" / job_id


def results_folders(state: Path) -> list[Path]:
    """The results folder of every job of ``state`` that has one, the oldest run first."""
    found = [summary.parent for summary in state.glob("jobs/*/results/summary.json")]
    return sorted(found, key=lambda folder: (folder / "summary.json").stat().st_mtime)


def live_folder(folder: Path) -> Path:
    """Where the job in ``folder`` keeps its live view (:mod:`run.live_view`): written there by
    its run on the server, or by a worker's relay (:mod:`lab.live_relay`)."""
    return folder / "live"


def program_file(folder: Path) -> Path:
    """The job's program: a policy's model if it was one, else its Python file."""
    policy = folder / "program.onnx"
    return policy if policy.is_file() else folder / "program.py"


def run_job(state: Path, job_id: str) -> None:
    from lab.server_settings import ServerSettings
    from run.backends import is_physical

    queue = JobQueue(state / "lab.sqlite")
    job = queue.get(job_id)
    settings = ServerSettings.load(state)
    options = JobOptions.from_json(json.loads(job.options))
    folder = job_folder(state, job_id)
    clear_earlier_attempt(folder)
    phases = check_then_run if is_physical(settings.backend) else check_beside_run
    ended = phases(queue, job, folder, options, settings)
    if ended is not None and ended[0] == "error":
        queue.lab_failed(job_id, ended[1])  # the lab's fault, not the program's: once more
    elif ended is not None:
        queue.move(job_id, *ended)


ATTEMPT_OUTPUTS = ("check", "check.json", "results", "live")
"""What an attempt at a job writes in its folder, beside the job's inputs and its ``job.log``
(which every attempt appends to)."""


def clear_earlier_attempt(folder: Path) -> None:
    """Remove what an earlier attempt at the job left (one the lab failed, or whose server was
    killed mid-job): the results a user gets are the last attempt's alone, with no
    ``error.txt`` or check of an attempt before it."""
    for name in ATTEMPT_OUTPUTS:
        path = folder / name
        if path.is_dir():
            shutil.rmtree(path)
        else:
            path.unlink(missing_ok=True)


def job_scenario(job: Job) -> JobScenario:
    """The job's scenario: a shipped one's name, or the text uploaded with it."""
    return JobScenario(job.scenario, job.scenario_toml)


def check_then_run(
    queue: JobQueue, job: Job, folder: Path, options: JobOptions, settings: ServerSettings
) -> tuple[str, str] | None:
    """The check, then, if it passed, the run: the job's end (state and reason), None when it
    was told to stop (the runner says why)."""
    failed = check(folder, job_scenario(job), options, settings)
    if failed:
        return "failed", failed
    if queue.get(job.id).cancel_asked:
        return "cancelled", queue.get(job.id).reason
    queue.move(job.id, "running", "the check passed")
    return _ended(*run(folder, job_scenario(job), options, settings))


def check_beside_run(
    queue: JobQueue, job: Job, folder: Path, options: JobOptions, settings: ServerSettings
) -> tuple[str, str] | None:
    """On the twin: the check and the run at once (:mod:`lab.check_beside`). A failed check
    halts the run, drops its results and fails the job with the check's reason."""
    from lab.check_beside import CheckBeside
    from lab.pilot import Halt

    halt = Halt()

    def heard(failed: str) -> None:
        if failed:
            halt.reason = failed
        else:
            queue.say(job.id, "the check passed")

    queue.move(job.id, "running", "on the twin: its check goes beside the run")
    scenario = job_scenario(job)
    beside = CheckBeside(lambda: check(folder, scenario, options, settings), heard)
    try:
        ended_by, said = run(folder, scenario, options, settings, halt)
        if ended_by == "terminate":
            return None
        failed = beside.verdict()
    finally:
        beside.stop()  # (a check that has given its verdict has ended already)
    if failed:
        if ended_by == halt.reason:
            print(f"the run was halted: {failed}", flush=True)
        shutil.rmtree(folder / "results", ignore_errors=True)  # a failed program's run is not its results
        return "failed", failed
    return _ended(ended_by, said)


def _ended(ended_by: str, said: str) -> tuple[str, str] | None:
    """A run's end as the job's: done, failed (the program's doing), error (a fault of the
    lab's own stack: its traceback in results/error.txt), or None when told to stop."""
    if ended_by == "terminate":
        return None  # told to stop (a cancel, the time limit, the server stopping): the runner says why
    if ended_by in ("finished", "time ran out"):
        return "done", said
    if ended_by == "error":
        return "error", "the run ended on a fault of the lab's own (its traceback in results/error.txt)"
    return "failed", f"the run ended: {ended_by}"


def check(folder: Path, scenario: JobScenario, options: JobOptions, settings: ServerSettings) -> str:
    """The check on the twin, its verdict into ``check.json``; why it failed ("" if it passed)."""
    from lab.check import check_program

    report = check_program(
        program_file(folder),
        scenario.name,
        config=scenario.config(faults=options.faults),
        episodes=options.episodes,
        faults=options.faults,
        seed=0,
        out=folder / "check",
        duration_s=options.duration_s,
        feedback="truth",
        safety=settings.safety,
    )
    (folder / "check.json").write_text(json.dumps(report.as_json(), indent=2))
    if report.passed:
        return ""
    first = (report.violations() + report.errors())[0]
    return f"the check failed: episode {first['episode']}: {first['message']}"


def run(
    folder: Path,
    scenario: JobScenario,
    options: JobOptions,
    settings: ServerSettings,
    halt: Halt | None = None,
) -> tuple[str, str]:
    """The program on the server's backend, everything into ``results/``; how the run ended
    and what it comes to (the run's headline). A ``halt`` given a reason ends the run at its
    next tick."""
    from lab.pilot import ProgramPilot
    from lab.process import ProgramFailed, ProgramProcess
    from run.opening import open_run
    from run.spec import OutputSpec, RunSpec

    config = scenario.config(profile=settings.profile)
    results = folder / "results"
    results.mkdir(parents=True, exist_ok=True)
    process = ProgramProcess(program_file(folder), results / "scratch", results / "output.txt")
    pilot = ProgramPilot.for_config(process, config, halt)
    spec = RunSpec(
        config=config,
        profile=settings.profile,
        backend=settings.backend,
        backend_options=settings.backend_options(),
        feedback="camera",
        controller=pilot,
        safety=settings.safety,
        output=OutputSpec(folder=results, video=True, live=live_folder(folder)),
    )
    try:
        with open_run(spec) as opened:
            result = opened.drive(options.duration_s, start=pilot.start, ends=(ProgramFailed,))
    finally:
        process.close()
    from twin.replay_report import replay_table_run

    replay_table_run(opened, result)  # on the table: replay.json and wheel_frames.csv, after the loop
    return result.ended_by, result.headline()


def main(argv: list[str]) -> int:
    """``STATE_DIR JOB_ID SERVER_PID``."""
    import fcntl

    from run.signals import Terminated, die_with, sigterm_raises

    state, job_id = Path(argv[0]), argv[1]
    with sigterm_raises():
        die_with(int(argv[2]))
        with open(state / "backend.lock", "w") as lock:
            try:
                # one job on the backend at a time, even beside one a dead server left
                # stopping its robots
                fcntl.flock(lock, fcntl.LOCK_EX)
                run_job(state, job_id)
            except Terminated:
                return 143  # the program's process and the robots were stopped on the way out
    return 0


def leave(code: int) -> None:
    """Exit now, without the interpreter's teardown: by then the job's end is in the queue and
    every file of its results is closed, and the teardown (a thousand modules, the recording
    library's exit hook) held the runner, which waits for this process, a further ~0.3 s."""
    import logging
    import os

    logging.shutdown()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


if __name__ == "__main__":
    leave(main(sys.argv[1:]))
