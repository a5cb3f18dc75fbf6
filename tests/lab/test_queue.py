"""The lab's queue: jobs in order, states with their reasons, positions, and nothing lost when
the server dies under a job."""

from __future__ import annotations

import pytest

from lab.queue import JobQueue


def test_jobs_are_taken_oldest_first_and_know_their_place(tmp_path):
    queue = JobQueue(tmp_path / "lab.sqlite")
    a, b, c = (queue.submit(user, "p.py", "four_robots", "{}") for user in ("ann", "bo", "ann"))
    assert [queue.position(j) for j in (a, b, c)] == [0, 1, 2]
    assert queue.positions() == {a.id: 0, b.id: 1, c.id: 2}
    claimed = queue.claim()
    assert (
        claimed is not None and claimed.id == a.id and claimed.state == "checking" and claimed.attempts == 1
    )
    assert queue.position(queue.get(b.id)) == 1  # the job being checked is ahead of it
    assert queue.positions() == {b.id: 1, c.id: 2}
    assert queue.position(queue.get(a.id)) is None
    assert [j.id for j in queue.jobs("ann")] == [a.id, c.id]
    running = queue.move(a.id, "running", "checked beside the run")
    said = queue.say(a.id, "the check passed")  # a new reason, the same state since the same time
    assert (said.state, said.reason, said.state_s) == ("running", "the check passed", running.state_s)
    done = queue.move(a.id, "done", "4 of 4 robots home")
    assert done.ended_s is not None and done.reason == "4 of 4 robots home"
    assert queue.move(a.id, "failed", "late").state == "done"  # a final state stays
    assert queue.say(a.id, "late").reason == "4 of 4 robots home"


def test_a_queued_job_is_cancelled_at_once_and_a_running_one_is_asked_to_stop(tmp_path):
    queue = JobQueue(tmp_path / "lab.sqlite")
    first, second = queue.submit("ann", "p.py", "s", "{}"), queue.submit("ann", "p.py", "s", "{}")
    queue.claim()
    assert queue.cancel(second.id, "ann").state == "cancelled"
    asked = queue.cancel(first.id, "admin")
    assert asked.state == "checking" and asked.cancel_asked and asked.reason == "cancelled by admin"
    assert queue.claim() is None


def test_a_server_killed_under_a_job_queues_it_again_once_then_fails_it_as_interrupted(tmp_path):
    path = tmp_path / "lab.sqlite"
    job = JobQueue(path).submit("ann", "p.py", "s", "{}")
    JobQueue(path).claim()
    again = JobQueue(path)  # a new server on the same state
    (recovered,) = again.recover()
    assert recovered.state == "queued" and "interrupted" in recovered.reason
    assert again.position(recovered) == 0
    again.claim()
    again.move(job.id, "running")
    (failed,) = JobQueue(path).recover()
    assert failed.state == "failed" and failed.reason.startswith("interrupted") and "2 times" in failed.reason


def test_an_unknown_state_or_job_is_refused(tmp_path):
    queue = JobQueue(tmp_path / "lab.sqlite")
    job = queue.submit("ann", "p.py", "s", "{}")
    with pytest.raises(ValueError, match="no job state 'finished'"):
        queue.move(job.id, "finished")
    with pytest.raises(KeyError):
        queue.get("nope")
