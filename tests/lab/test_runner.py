"""The lab server's runner: whose fault an end was. A job the lab itself fails to run (its
process ends without a verdict) is queued again once, then ends in ``error`` with the reason;
the program's own failures are ``failed`` (tests/lab/test_server.py)."""

from __future__ import annotations

import time

import pytest

from lab.job import job_folder
from lab.queue import FINAL, JobQueue
from lab.runner import JobRunner
from lab.server_settings import ServerSettings

WAIT_S = 300.0


def test_a_job_the_lab_cannot_run_is_retried_once_then_an_error(tmp_path):
    state = tmp_path / "state"
    queue = JobQueue(state / "lab.sqlite")
    job = queue.submit("ann", "p.py", "maze", "{}")
    job_folder(state, job.id).mkdir(parents=True)
    # no server.json in the state folder: the job's process cannot start its job (the lab's
    # fault, not the program's, which is never run)
    runner = JobRunner(state, queue, ServerSettings(), poll_s=0.05)
    runner.start()
    try:
        deadline = time.monotonic() + WAIT_S
        while queue.get(job.id).state not in FINAL:
            assert time.monotonic() < deadline, queue.get(job.id)
            time.sleep(0.05)
    finally:
        runner.stop()
    ended = queue.get(job.id)
    assert ended.state == "error" and ended.attempts == 2, ended
    assert ended.reason == (
        "the job's process ended without a verdict (exit code 1), 2 times: the lab could not run it"
    )
    assert "server.json" in (job_folder(state, job.id) / "job.log").read_text()  # the lab's log says why


@pytest.mark.parametrize(
    ("ended_by", "state"),
    [
        ("finished", "done"),
        ("time ran out", "done"),
        ("step(obs) took longer than its 100 ms: stopped", "failed"),  # the program's
        ("error", "error"),  # a fault of the stack's own, in the run
        ("terminate", None),  # told to stop: the runner says why
    ],
)
def test_a_run_s_end_says_whose_fault_it_was(ended_by, state):
    from lab.job import _ended

    ended = _ended(ended_by, "maze: 4/4 robots reached their goals")
    assert (ended[0] if ended else None) == state
