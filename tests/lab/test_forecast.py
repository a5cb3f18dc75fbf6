"""Where each queued job stands on the tables that take from the queue: one runner, two
tables beside it, and a job that asked for a table nobody serves."""

from __future__ import annotations

import json

import pytest
from starlette.testclient import TestClient

from lab.forecast import Table, forecast
from lab.jobs import START_S
from lab.queue import JobQueue
from lab.server import create_app
from tests.lab.test_leases import ANN, LOCAL, WORKERS, job, lease


def submit(queue: JobQueue, user: str, duration_s: float | None = None, table: str | None = None):
    options = {} if duration_s is None else {"duration_s": duration_s}
    return queue.submit(user, "p.py", "s", json.dumps(options), table=table)


def test_on_one_runner_a_job_waits_for_what_is_left_of_the_active_one_and_each_taken_before_it(tmp_path):
    queue = JobQueue(tmp_path / "lab.sqlite")
    running = submit(queue, "ann", 100.0)
    second, third, fourth = submit(queue, "ann", 30.0), submit(queue, "bo", 600.0), submit(queue, "bo")
    started = queue.claim("twin")
    assert started.id == running.id
    now = started.started_s + 40.0
    ahead = forecast(*queue.line(), [Table("twin")], 300.0, now)
    left = 100.0 + START_S - 40.0
    # bo's first comes before ann's second (round-robin); a job past the limit counts the limit
    assert {j: (f.position, f.eta_s) for j, f in ahead.items()} == {
        third.id: (1, pytest.approx(left, abs=0.1)),
        second.id: (2, pytest.approx(left + 300.0, abs=0.1)),
        fourth.id: (3, pytest.approx(left + 300.0 + 30.0 + START_S, abs=0.1)),
    }
    assert all(f.waiting_for is None for f in ahead.values())
    late = forecast(*queue.line(), [Table("twin")], 300.0, now + 1000.0)
    assert (late[third.id].position, late[third.id].eta_s) == (1, 0.0)  # past its time: next


def test_two_tables_take_the_line_as_each_comes_free_and_a_table_s_own_job_waits_for_it(tmp_path):
    """Tables a (busy for 45 s more) and b (free): b takes the first job at once; the job for
    a waits for a, and the next job for any table goes where it starts first."""
    queue = JobQueue(tmp_path / "lab.sqlite")
    busy = submit(queue, "ann", 60.0, table="a")
    started = queue.claim("a", worker="wa", lease_s=30.0)
    assert started.id == busy.id
    anywhere = submit(queue, "bo", 20.0)
    on_a = submit(queue, "cy", 10.0, table="a")
    later = submit(queue, "dee", 10.0)
    now = started.started_s + 30.0
    ahead = forecast(*queue.line(), [Table("a", "wa"), Table("b", "wb")], 1800.0, now)
    left_a = 60.0 + START_S - 30.0
    assert ahead[anywhere.id].eta_s == 0.0 and ahead[anywhere.id].position == 1  # a's job is ahead of it
    assert ahead[on_a.id].eta_s == pytest.approx(left_a) and ahead[on_a.id].position == 1  # behind a's
    # b comes free at 35 s, before a (45 s, then its own job): the last job goes on b, after
    # a's running job and b's first (a's own is taken later)
    assert ahead[later.id].eta_s == pytest.approx(20.0 + START_S)
    assert ahead[later.id].position == 2


def test_a_job_for_a_table_nobody_serves_says_so_and_gets_no_estimate(tmp_path):
    queue = JobQueue(tmp_path / "lab.sqlite")
    first, lost = submit(queue, "ann"), submit(queue, "bo", table="c")
    ahead = forecast(*queue.line(), [Table("a", "wa"), Table("b", "wb")], 1800.0, 0.0)
    assert ahead[first.id].eta_s == 0.0
    assert (
        ahead[lost.id].eta_s is None and ahead[lost.id].position == 1
    )  # a worker of c takes the first first
    assert (
        ahead[lost.id].waiting_for == "no worker of table c has asked for work lately (tables served: a, b)"
    )
    none = forecast(*queue.line(), [], 1800.0, 0.0)
    assert none[first.id].eta_s is None and none[first.id].waiting_for.startswith(
        "no table takes jobs from this lab yet"
    )


def test_a_server_of_workers_only_says_what_a_job_waits_for_until_its_table_asks(tmp_path):
    queue = JobQueue(tmp_path / "state" / "lab.sqlite")
    lab = TestClient(create_app(tmp_path / "state", queue, WORKERS), base_url=LOCAL)
    submitted = lab.post("/api/jobs", json=job(options={"table": "lab-b"}), headers=ANN).json()
    assert submitted["eta_s"] is None and submitted["waiting_for"].startswith("no table takes jobs")
    assert lease(lab, "worker-a", table="lab-a")["job"] is None  # not its table's
    status = lab.get(f"/api/jobs/{submitted['id']}", headers=ANN).json()
    assert (
        status["waiting_for"] == "no worker of table lab-b has asked for work lately (tables served: lab-a)"
    )
    listed = lab.get("/api/jobs", headers=ANN).json()["jobs"]
    assert [j["waiting_for"] for j in listed] == [status["waiting_for"]]
    assert lease(lab, "worker-b", table="lab-b")["job"]["id"] == submitted["id"]
    taken = lab.get(f"/api/jobs/{submitted['id']}", headers=ANN).json()
    assert (taken["state"], taken["position"], taken["eta_s"], taken["waiting_for"]) == (
        "checking",
        None,
        None,
        None,
    )
