"""The lab's queue: jobs in order, states with their reasons, positions, and nothing lost when
the server dies under a job; fair shares across users; whose fault an end was."""

from __future__ import annotations

import sqlite3

import pytest

from lab.forecast import Table, forecast
from lab.jobs import Job
from lab.queue import FairShare, JobQueue, QueueRefused


def position(queue: JobQueue, job: Job) -> int | None:
    """A queued job's place on one table (the server's runner); None once it has left the queue."""
    ahead = forecast(*queue.line(), [Table("twin")], 1800.0, queue.clock())
    return ahead[job.id].position if job.id in ahead else None


def test_jobs_are_taken_oldest_first_and_know_their_place(tmp_path):
    queue = JobQueue(tmp_path / "lab.sqlite")
    a, b, c = (queue.submit(user, "p.py", "four_robots", "{}") for user in ("ann", "bo", "ann"))
    assert [j.id for j in queue.line()[1]] == [a.id, b.id, c.id]
    claimed = queue.claim()
    assert (
        claimed is not None and claimed.id == a.id and claimed.state == "checking" and claimed.attempts == 1
    )
    assert queue.line() == ([claimed], [queue.get(b.id), queue.get(c.id)])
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


def test_a_server_killed_under_a_job_queues_it_again_once_then_reports_a_lab_error(tmp_path):
    path = tmp_path / "lab.sqlite"
    job = JobQueue(path).submit("ann", "p.py", "s", "{}")
    JobQueue(path).claim()
    again = JobQueue(path)  # a new server on the same state
    (recovered,) = again.recover()
    assert recovered.state == "queued" and "interrupted" in recovered.reason
    assert position(again, recovered) == 0
    again.claim()
    again.move(job.id, "running")
    (failed,) = JobQueue(path).recover()
    assert failed.state == "error" and failed.reason.startswith("interrupted") and "2 times" in failed.reason
    assert failed.ended_s is not None


def test_an_unknown_state_or_job_is_refused(tmp_path):
    queue = JobQueue(tmp_path / "lab.sqlite")
    job = queue.submit("ann", "p.py", "s", "{}")
    with pytest.raises(ValueError, match="no job state 'finished'"):
        queue.move(job.id, "finished")
    with pytest.raises(KeyError):
        queue.get("nope")


def test_one_user_s_thirty_jobs_leave_another_s_first_job_second_at_most(tmp_path):
    queue = JobQueue(tmp_path / "lab.sqlite")
    many = [queue.submit("ann", "p.py", "four_robots", "{}") for _ in range(30)]
    queue.claim()  # ann's first is running
    bo = queue.submit("bo", "p.py", "four_robots", "{}")
    assert position(queue, bo) <= 2
    assert position(queue, bo) == 2  # ann's running job and her second (their tags are equal)
    cy = queue.submit("cy", "p.py", "four_robots", "{}")
    assert position(queue, cy) == 3
    order = []
    while (job := queue.claim()) is not None:
        order.append(job.user)
        queue.move(job.id, "done")
    # round-robin once every user has had a turn, then ann's backlog
    assert order[:4] == ["ann", "bo", "cy", "ann"] and order[4:] == ["ann"] * 27
    assert len(many) == 30


def test_round_robin_keeps_turns_an_idle_user_comes_back_to_no_credit(tmp_path):
    """A user who comes back after a while is not owed the turns missed: its job is tagged
    after the job last taken, not at the start."""
    queue = JobQueue(tmp_path / "lab.sqlite")
    for _ in range(5):
        queue.submit("ann", "p.py", "s", "{}")
    for _ in range(3):
        queue.move(queue.claim().id, "done")
    bo = [queue.submit("bo", "p.py", "s", "{}") for _ in range(3)]
    assert [position(queue, job) for job in bo] == [1, 3, 4]  # ann's 4th (same tag, earlier), then turns


def test_an_admin_s_job_goes_first(tmp_path):
    queue = JobQueue(tmp_path / "lab.sqlite")
    ann = [queue.submit("ann", "p.py", "s", "{}") for _ in range(3)]
    lab = queue.submit("lab", "p.py", "s", "{}", admin=True)
    assert position(queue, lab) == 0 and position(queue, queue.get(ann[0].id)) == 1
    assert queue.claim().id == lab.id


def test_a_user_s_share_has_a_cap_and_a_rate_an_admin_neither(tmp_path):
    queue = JobQueue(tmp_path / "lab.sqlite")
    share = FairShare(max_queued=2, per_minute=3)
    for _ in range(2):
        queue.submit("ann", "p.py", "s", "{}", share=share)
    with pytest.raises(QueueRefused, match="ann has 2 jobs queued, the most a user may have waiting"):
        queue.submit("ann", "p.py", "s", "{}", share=share)
    queue.move(queue.claim().id, "done")
    queue.submit("ann", "p.py", "s", "{}", share=share)  # room again: one has started
    queue.move(queue.claim().id, "done")
    with pytest.raises(QueueRefused, match=r"ann has submitted 3 jobs in the last minute.*again in \d+ s"):
        queue.submit("ann", "p.py", "s", "{}", share=share)
    queue.submit("bo", "p.py", "s", "{}", share=share)  # another user's share is its own
    for _ in range(5):
        queue.submit("lab", "p.py", "s", "{}", share=share, admin=True)
    assert len(queue.jobs("lab")) == 5


def test_a_job_the_lab_failed_is_retried_once_then_an_error(tmp_path):
    queue = JobQueue(tmp_path / "lab.sqlite")
    job = queue.submit("ann", "p.py", "s", "{}")
    queue.claim()
    again = queue.lab_failed(job.id, "the job's process ended without a verdict (exit code 1)")
    assert again.state == "queued" and again.reason.endswith("; queued again")
    queue.claim()
    ended = queue.lab_failed(job.id, "the job's process ended without a verdict (exit code 1)")
    assert ended.state == "error" and "2 times: the lab could not run it" in ended.reason


def test_a_queue_from_before_fair_share_opens_with_its_jobs(tmp_path):
    path = tmp_path / "lab.sqlite"
    db = sqlite3.connect(path)
    db.executescript(
        "CREATE TABLE jobs (id TEXT PRIMARY KEY, user TEXT NOT NULL, program TEXT NOT NULL,"
        " scenario TEXT NOT NULL, options TEXT NOT NULL, state TEXT NOT NULL,"
        " reason TEXT NOT NULL DEFAULT '', submitted_s REAL NOT NULL, state_s REAL NOT NULL,"
        " started_s REAL, ended_s REAL, attempts INTEGER NOT NULL DEFAULT 0,"
        " cancel_asked INTEGER NOT NULL DEFAULT 0, seq INTEGER NOT NULL);"
        "INSERT INTO jobs (id, user, program, scenario, options, state, submitted_s, state_s, seq)"
        " VALUES ('old', 'ann', 'p.py', 'maze', '{}', 'queued', 1.0, 1.0, 1);"
    )
    db.commit()
    db.close()
    queue = JobQueue(path)
    new = queue.submit("bo", "p.py", "s", "{}")
    assert queue.get("old").scenario_toml is None and position(queue, new) == 1
    assert queue.claim().id == "old"
