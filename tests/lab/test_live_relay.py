"""A job running on a worker is seen live on its server: the worker relays the job's live
view under its lease, the server serves it as its own job's, and refuses it from anyone
without the lease."""

from __future__ import annotations

import base64
import json

import pytest
from starlette.testclient import TestClient

from lab.client import LabClientError
from lab.live_relay import LiveRelay
from lab.queue import JobQueue
from lab.server import create_app
from run.live_view import LIVE_FRAME, LIVE_STATE, write_whole
from tests.lab.test_leases import ANN, LOCAL, WORKER, WORKERS, job, lease

JPEG = b"\xff\xd8\xff\xe0" + bytes(100)
"""What the server checks of a frame: a JPEG's first bytes."""


class Through:
    """A worker's client, through the test's own HTTP client."""

    def __init__(self, lab: TestClient) -> None:
        self.lab = lab

    def post(self, path: str, body: dict) -> dict:
        answer = self.lab.post(path, json=body, headers=WORKER)
        if answer.status_code >= 400:
            raise LabClientError(answer.json()["error"], answer.status_code)
        return answer.json()


@pytest.fixture
def lab(tmp_path):
    queue = JobQueue(tmp_path / "state" / "lab.sqlite")
    return TestClient(create_app(tmp_path / "state", queue, WORKERS), base_url=LOCAL)


def view(t_s: float, frame: int) -> dict:
    return {"t_s": t_s, "table_m": [1.2, 0.8], "robots": [{"id": 1, "state": "following"}], "frame": frame}


def test_a_worker_s_job_is_seen_live_on_the_server_frame_after_frame(lab, tmp_path):
    submitted = lab.post("/api/jobs", json=job(), headers=ANN).json()
    leased = lease(lab, "table-a", table="twin")
    assert lab.get(f"/api/jobs/{submitted['id']}/live", headers=ANN).status_code == 404  # nothing yet
    folder = tmp_path / "worker" / "live"
    folder.mkdir(parents=True)
    relay = LiveRelay(Through(lab), submitted["id"], leased["lease"], folder)
    assert relay.relay() and relay.sent == 0  # the job has written no view yet
    write_whole(folder / LIVE_FRAME, JPEG)
    write_whole(folder / LIVE_STATE, json.dumps(view(1.5, 1)).encode())
    assert relay.relay() and relay.sent == 1
    assert relay.relay() and relay.sent == 1  # unchanged: not sent again
    assert lab.get(f"/api/jobs/{submitted['id']}/live", headers=ANN).json() == view(1.5, 1)
    assert lab.get(f"/api/jobs/{submitted['id']}/live.jpg", headers=ANN).content == JPEG
    write_whole(folder / LIVE_STATE, json.dumps(view(1.75, 2)).encode())
    relay.start()
    relay.stop()  # (it sends the view as the run ended)
    assert relay.sent == 2 and lab.get(f"/api/jobs/{submitted['id']}/live", headers=ANN).json()["t_s"] == 1.75


def test_a_live_view_without_the_lease_or_not_a_view_is_refused(lab, tmp_path):
    submitted = lab.post("/api/jobs", json=job(), headers=ANN).json()
    leased = lease(lab, "table-a", table="twin")
    path = f"/api/worker/jobs/{submitted['id']}/live"
    good = {"lease": leased["lease"], "state": view(1.0, 1), "frame": base64.b64encode(JPEG).decode()}
    stale = lab.post(path, json={**good, "lease": "0" * 32}, headers=WORKER)
    assert stale.status_code == 409 and "not under this lease" in stale.json()["error"]
    assert lab.post(path, json=good, headers=ANN).status_code == 403  # only workers relay
    for bad, says in (
        ({"state": "robots"}, "says the job's state (an object)"),
        ({"frame": "%%%"}, "frame is not base64"),
        ({"frame": base64.b64encode(b"GIF89a").decode()}, "frame is not a JPEG"),
    ):
        refused = lab.post(path, json={**good, **bad}, headers=WORKER)
        assert refused.status_code == 400 and says in refused.json()["error"], refused.json()
    relay = LiveRelay(Through(lab), submitted["id"], "0" * 32, tmp_path)
    write_whole(tmp_path / LIVE_STATE, json.dumps(view(1.0, 0)).encode())
    assert relay.relay() is False  # a refused lease ends the relay
