"""Jobs leased to workers, on a test's own clock: tables, heartbeats, leases that lapse (the job
queued again once, then interrupted), an end recorded exactly once, and a worker back with
a stale lease that is heard no more; over the queue and over the server's API."""

from __future__ import annotations

import base64
import io
import tarfile

import pytest
from starlette.testclient import TestClient

from lab.job import job_folder
from lab.queue import JobQueue
from lab.server import User, Users, create_app
from lab.worker_api import WorkerSettings
from tests.lab.test_api import LOCAL, STILL, job

LEASE_S = 30.0


class Clock:
    def __init__(self) -> None:
        self.now_s = 1_000_000.0

    def __call__(self) -> float:
        return self.now_s


@pytest.fixture
def clock() -> Clock:
    return Clock()


@pytest.fixture
def queue(tmp_path, clock) -> JobQueue:
    return JobQueue(tmp_path / "lab.sqlite", clock=clock)


def test_a_job_that_asks_for_a_table_goes_to_a_worker_of_that_table(queue):
    anywhere = queue.submit("ann", "p.py", "s", "{}")
    on_b = queue.submit("ann", "p.py", "s", "{}", table="table-b")
    first = queue.claim("table-a", worker="a1", lease_s=LEASE_S)
    assert first.id == anywhere.id and first.worker == "a1" and first.lease
    assert queue.claim("table-a", worker="a1", lease_s=LEASE_S) is None  # b's job waits for b
    taken = queue.claim("table-b", worker="b1", lease_s=LEASE_S)
    assert taken.id == on_b.id and taken.table_name == "table-b" and taken.lease != first.lease
    assert queue.get(on_b.id).as_json()["table"] == "table-b" and "lease" not in taken.as_json()


def test_a_lapsed_lease_queues_its_job_again_once_then_it_is_interrupted(queue, clock):
    job = queue.submit("ann", "p.py", "s", "{}")
    queue.claim("twin", worker="w1", lease_s=LEASE_S)
    clock.now_s += LEASE_S  # at the lapse, not past it: still held
    assert queue.expire_leases() == []
    clock.now_s += 0.001
    (again,) = queue.expire_leases()
    assert again.state == "queued" and again.lease is None and again.attempts == 1
    assert again.reason == "interrupted: its worker w1 was lost mid-job (its lease lapsed); queued again"
    assert queue.line() == ([], [again])  # first in line
    queue.claim("twin", worker="w2", lease_s=LEASE_S)
    clock.now_s += LEASE_S + 1
    (ended,) = queue.expire_leases()
    assert ended.state == "error" and ended.ended_s == clock.now_s
    assert ended.reason == (
        "interrupted: its worker w2 was lost mid-job (its lease lapsed), 2 times: the lab could not run it"
    )
    assert job.id == ended.id and queue.expire_leases() == []


def test_heartbeats_hold_the_lease_and_carry_the_phase(queue, clock):
    job = queue.submit("ann", "p.py", "s", "{}")
    lease = queue.claim("twin", worker="w1", lease_s=LEASE_S).lease
    for _ in range(5):  # five leases' time in all, never a whole lease without a word
        clock.now_s += 0.9 * LEASE_S
        beat = queue.heartbeat(job.id, lease, "running", "the check passed", LEASE_S)
        assert beat is not None and queue.expire_leases() == []
    assert (beat.state, beat.reason, beat.lease_until_s) == (
        "running",
        "the check passed",
        clock.now_s + LEASE_S,
    )
    assert queue.heartbeat(job.id, "not-the-lease", "running", "", LEASE_S) is None
    queue.cancel(job.id, "lab")
    kept = queue.heartbeat(job.id, lease, "running", "still going", LEASE_S)
    assert kept.cancel_asked and kept.reason == "cancelled by lab"  # a cancel's reason stays
    with pytest.raises(ValueError, match="a heartbeat's state is checking or running, not 'done'"):
        queue.heartbeat(job.id, lease, "done", "", LEASE_S)
    clock.now_s += 2 * LEASE_S
    (lost,) = queue.expire_leases()
    assert lost.state == "cancelled" and lost.reason == "cancelled by lab (its worker was lost)"


def test_an_end_is_recorded_once_and_only_under_its_lease(queue, clock, tmp_path):
    job = queue.submit("ann", "p.py", "s", "{}")
    stale = queue.claim("twin", worker="w1", lease_s=LEASE_S).lease
    clock.now_s += LEASE_S + 1
    assert queue.record(job.id, stale, "done", "late") is False  # lapsed, though not yet swept
    queue.expire_leases()
    lease = queue.claim("twin", worker="w2", lease_s=LEASE_S).lease
    assert queue.heartbeat(job.id, stale, "running", "", LEASE_S) is None
    archive, to = tmp_path / "w2.partial", tmp_path / "results.tar.gz"
    archive.write_bytes(b"w2's results")
    assert queue.record(job.id, stale, "done", "w1's", archive=archive, to=to) is False
    assert archive.is_file() and not to.exists()  # a stale end moves nothing
    assert queue.record(job.id, lease, "done", "2/2 robots home", archive=archive, to=to) is True
    ended = queue.get(job.id)
    assert (ended.state, ended.reason, ended.attempts) == ("done", "2/2 robots home", 2)
    assert to.read_bytes() == b"w2's results" and not archive.exists()
    clock.now_s += 5
    assert queue.record(job.id, lease, "done", "2/2 robots home") is True  # said again: taken once
    assert queue.get(job.id) == ended
    assert queue.record(job.id, lease, "failed", "another end") is False
    assert queue.record(job.id, stale, "done", "2/2 robots home") is False
    with pytest.raises(ValueError, match="a job's end is one of done, failed, error, cancelled or queued"):
        queue.record(job.id, lease, "running", "")


def test_a_restarted_server_keeps_its_workers_jobs_and_requeues_its_own(tmp_path, clock):
    path = tmp_path / "lab.sqlite"
    queue = JobQueue(path, clock=clock)
    own, leased = queue.submit("ann", "p.py", "s", "{}"), queue.submit("bo", "p.py", "s", "{}")
    queue.claim("twin")  # the server's own runner: no lease
    queue.claim("twin", worker="w1", lease_s=LEASE_S)
    clock.now_s += 10 * LEASE_S  # the server was down a long while: its worker could not say a word
    (recovered,) = JobQueue(path, clock=clock).recover(LEASE_S)
    assert recovered.id == own.id and recovered.state == "queued" and "interrupted" in recovered.reason
    kept = queue.get(leased.id)
    assert kept.state == "checking" and kept.lease_until_s == clock.now_s + LEASE_S
    assert queue.expire_leases() == []


# ------------------------------------------------------------------------- over the API
WORKERS = Users(
    {
        "ann-0123456789abcdef": User("ann"),
        "w-01234567890abcdefg": User("bench", worker=True),
    }
)


@pytest.fixture
def lab(tmp_path, queue):
    app = create_app(tmp_path / "state", queue, WORKERS, workers=WorkerSettings(lease_s=LEASE_S))
    return TestClient(app, base_url=LOCAL)


def as_user(token: str) -> dict[str, str]:
    return {"Authorization": f"Bearer {token}"}


ANN, WORKER = as_user("ann-0123456789abcdef"), as_user("w-01234567890abcdefg")


def lease(lab: TestClient, name: str, table: str = "twin") -> dict:
    answer = lab.post(
        "/api/worker/lease", json={"worker": name, "table": table, "backend": "twin"}, headers=WORKER
    )
    assert answer.status_code == 200, answer.json()
    return answer.json()


def archive_of(files: dict[str, bytes]) -> bytes:
    data = io.BytesIO()
    with tarfile.open(fileobj=data, mode="w:gz") as tar:
        for name, content in files.items():
            member = tarfile.TarInfo(name)
            member.size = len(content)
            tar.addfile(member, io.BytesIO(content))
    return data.getvalue()


def test_a_worker_back_with_a_stale_lease_cannot_record_its_result(lab, clock, tmp_path):
    submitted = lab.post("/api/jobs", json=job(options={"table": "twin"}), headers=ANN).json()
    first = lease(lab, "twin-a")
    assert first["job"]["id"] == submitted["id"] and "lease" not in first["job"]
    assert base64.b64decode(first["files"]["program.py"]).decode() == STILL
    assert first["settings"] == {"safety": "barriers", "job_limit_s": 1800.0, "lease_s": LEASE_S}
    path = f"/api/worker/jobs/{submitted['id']}"
    beat = lab.post(
        f"{path}/heartbeat",
        json={"lease": first["lease"], "state": "running", "reason": "going"},
        headers=WORKER,
    )
    assert beat.json() == {"cancel": False, "reason": "going"}
    status = lab.get(f"/api/jobs/{submitted['id']}", headers=ANN).json()
    assert (status["state"], status["worker"], status["table"]) == ("running", "twin-a", "twin")
    clock.now_s += LEASE_S + 1  # twin-a is cut off past its lease
    second = lease(lab, "twin-b")  # the lease's asker sweeps lapsed leases first
    assert second["job"]["id"] == submitted["id"] and second["job"]["attempts"] == 2
    stale = {"lease": first["lease"], "state": "done", "reason": "twin-a's"}
    refused = lab.post(f"{path}/heartbeat", json={**stale, "state": "running"}, headers=WORKER)
    assert refused.status_code == 409 and "not under this lease" in refused.json()["error"]
    upload = lab.post(
        f"{path}/archive?lease={first['lease']}",
        content=archive_of({"who": b"twin-a"}),
        headers={**WORKER, "Content-Type": "application/gzip"},
    )
    assert upload.status_code == 409
    assert lab.post(f"{path}/end", json=stale, headers=WORKER).status_code in (400, 409)
    results = archive_of({"who": b"twin-b"})
    upload = lab.post(
        f"{path}/archive?lease={second['lease']}",
        content=results,
        headers={**WORKER, "Content-Type": "application/gzip"},
    )
    assert upload.json() == {"received_bytes": len(results)}
    end = {"lease": second["lease"], "state": "done", "reason": "2/2 robots home"}
    assert lab.post(f"{path}/end", json=end, headers=WORKER).json() == {"recorded": True}
    ended = lab.get(f"/api/jobs/{submitted['id']}", headers=ANN).json()
    assert (ended["state"], ended["reason"], ended["worker"], ended["attempts"]) == (
        "done",
        "2/2 robots home",
        "twin-b",
        2,
    )
    assert lab.get(f"{path.replace('worker/', '')}/results", headers=ANN).content == results
    assert lab.post(f"{path}/end", json=end, headers=WORKER).json() == {"recorded": True}  # said twice: once
    assert lab.get(f"/api/jobs/{submitted['id']}", headers=ANN).json() == ended
    assert lab.post(f"{path}/end", json=stale, headers=WORKER).status_code == 409
    listed = {w["name"]: w for w in lab.get("/api/workers", headers=ANN).json()["workers"]}
    assert listed["twin-b"]["table"] == "twin" and listed["twin-b"]["job"] is None


def test_a_cancel_reaches_the_worker_and_only_workers_lease(lab, tmp_path):
    submitted = lab.post("/api/jobs", json=job(), headers=ANN).json()
    refused = lab.post("/api/worker/lease", json={"worker": "ann", "table": "twin"}, headers=ANN)
    assert refused.status_code == 403 and refused.json()["error"].startswith("ann is not a worker")
    bad = lab.post("/api/worker/lease", json={"worker": "Twin A", "table": "twin"}, headers=WORKER)
    assert bad.status_code == 400 and bad.json()["error"].startswith("worker: 'Twin A', expected a name")
    leased = lease(lab, "twin-a")
    path = f"/api/worker/jobs/{submitted['id']}"
    stopped = {
        "lease": leased["lease"],
        "state": "queued",
        "reason": "the lab worker stopped while it ran; queued again",
    }
    assert lab.post(f"{path}/end", json=stopped, headers=WORKER).json() == {"recorded": True}
    assert lab.get(f"/api/jobs/{submitted['id']}", headers=ANN).json()["state"] == "queued"
    assert (job_folder(tmp_path / "state", submitted["id"]) / "program.py").read_text() == STILL
    leased = lease(lab, "twin-b")  # the job's files go to the next worker
    assert base64.b64decode(leased["files"]["program.py"]).decode() == STILL
    lab.post(f"/api/jobs/{submitted['id']}/cancel", json={}, headers=ANN)
    beat = {"lease": leased["lease"], "state": "running", "reason": ""}
    assert lab.post(f"{path}/heartbeat", json=beat, headers=WORKER).json() == {
        "cancel": True,
        "reason": "cancelled by ann",
    }
    early = {"lease": leased["lease"], "state": "cancelled", "reason": "cancelled by ann"}
    answer = lab.post(f"{path}/end", json=early, headers=WORKER)
    assert answer.status_code == 400 and "its results come before its end" in answer.json()["error"]
