"""The lab server's API in this process, with no runner (its jobs stay queued): what a
submission may name, the guard against other sites' pages, sizes, tokens, fair shares."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from starlette.testclient import TestClient

from lab.job import job_folder
from lab.queue import FairShare, JobQueue
from lab.server import User, Users, create_app
from lab.sizes import MAX_BODY_BYTES, MAX_PROGRAM_BYTES
from stack.config import CONFIG_DIR
from tests.lab.test_scenarios import OWN

LOCAL = "http://127.0.0.1:8100"
STILL = "def step(obs):\n    return {}\n"


def lab(
    tmp_path: Path, users: Users | None = None, share: FairShare | None = None
) -> tuple[TestClient, JobQueue]:
    state = tmp_path / "state"
    queue = JobQueue(state / "lab.sqlite")
    app = create_app(state, queue, users or Users(None), share=share, table="twin")  # (its runner idle)
    return TestClient(app, base_url=LOCAL), queue


def job(scenario: str = "maze", **more: object) -> dict:
    return {"program_name": "p.py", "program": STILL, "scenario": scenario, "options": {}, **more}


def test_a_server_path_as_scenario_is_refused_without_reading_it(tmp_path):
    client, queue = lab(tmp_path)
    for path in ("/etc/shadow", "/etc/passwd", str(CONFIG_DIR / "scenarios" / "maze.toml")):
        answer = client.post("/api/jobs", json=job(path))
        assert answer.status_code == 400
        error = answer.json()["error"]
        assert "a shipped scenario's name" in error and "not a path" in error, error
        assert "TOML" not in error.split("own as")[0] and "line" not in error and "root" not in error
    assert queue.jobs() == []


def test_a_job_s_scratch_toml_never_reaches_the_next_job(tmp_path):
    """One job's program leaves a scenario raising the robots' wheel limit in its scratch;
    the next submission names it, or sends its text: neither is taken."""
    client, queue = lab(tmp_path)
    first = client.post("/api/jobs", json=job("maze")).json()["id"]
    scratch = job_folder(tmp_path / "state", first) / "results" / "scratch"
    scratch.mkdir(parents=True)
    planted = scratch / "fast.toml"
    planted.write_text(f'include = "{CONFIG_DIR / "arena.toml"}"\n[robot]\nmax_wheel_rpm = 1000.0\n' + OWN)
    by_path = client.post("/api/jobs", json=job(str(planted)))
    assert by_path.status_code == 400 and "not a path" in by_path.json()["error"]
    by_text = client.post("/api/jobs", json={**job(), "scenario": None, "scenario_toml": planted.read_text()})
    assert by_text.status_code == 400
    assert by_text.json()["error"].startswith(
        "the uploaded scenario sets [robot]: a scenario sent to the lab"
    )
    assert [j.id for j in queue.jobs()] == [first]


def test_an_uploaded_scenario_is_queued_as_data(tmp_path):
    client, queue = lab(tmp_path)
    answer = client.post("/api/jobs", json={**job(), "scenario": None, "scenario_toml": OWN})
    assert answer.status_code == 201, answer.json()
    status = answer.json()
    assert status["scenario"] == "crossing" and status["scenario_uploaded"] is True
    assert "scenario_toml" not in status and queue.get(status["id"]).scenario_toml == OWN
    assert not any(p.suffix == ".toml" for p in job_folder(tmp_path / "state", status["id"]).iterdir())
    bad = client.post("/api/jobs", json={**job(), "scenario": None, "scenario_toml": OWN + "[radio]\n"})
    assert bad.status_code == 400 and "sets [radio]" in bad.json()["error"]


@pytest.mark.parametrize(
    ("headers", "status", "says"),
    [
        (
            {"Origin": "http://evil.example", "Sec-Fetch-Site": "cross-site", "Content-Type": "text/plain"},
            403,
            "another site's page may not use this lab server",
        ),
        ({"Content-Type": "text/plain"}, 415, "a request's body is JSON (Content-Type: application/json)"),
        ({"Content-Type": "application/x-www-form-urlencoded"}, 415, "not application/x-www-form-urlencoded"),
        ({"Origin": "http://127.0.0.1:9999", "Content-Type": "application/json"}, 403, "another site's page"),
        ({"Sec-Fetch-Site": "same-site", "Content-Type": "application/json"}, 403, "another site's page"),
        ({"Host": "evil.example:8100", "Content-Type": "application/json"}, 421, "answers to 127.0.0.1, ::1"),
    ],
    ids=["cross-site text/plain", "text/plain", "a form", "another port", "same-site", "rebound name"],
)
def test_without_a_users_file_only_its_own_site_is_answered(tmp_path, headers, status, says):
    client, queue = lab(tmp_path)
    answer = client.post("/api/jobs", content=json.dumps(job()), headers=headers)
    assert answer.status_code == status and says in answer.json()["error"], answer.json()
    assert queue.jobs() == []
    same = {"Origin": LOCAL, "Sec-Fetch-Site": "same-origin"}
    assert client.post("/api/jobs", json=job(), headers=same).status_code == 201  # its own page


def test_a_read_from_another_site_s_page_is_refused(tmp_path):
    client, _ = lab(tmp_path)
    other = {"Origin": "http://evil.example", "Sec-Fetch-Site": "cross-site", "Sec-Fetch-Mode": "cors"}
    assert client.get("/api/jobs", headers=other).status_code == 403
    assert client.get("/api/jobs", headers={"Host": "evil.example"}).status_code == 421
    assert client.get("/api/jobs").json() == {"jobs": []}  # a script, the console: no such headers


def test_a_cancel_from_another_site_s_form_is_refused(tmp_path):
    client, queue = lab(tmp_path)
    job_id = client.post("/api/jobs", json=job()).json()["id"]
    form = {"Origin": "null", "Sec-Fetch-Site": "cross-site", "Sec-Fetch-Mode": "navigate"}
    assert client.post(f"/api/jobs/{job_id}/cancel", headers=form).status_code == 403
    assert (
        client.post(f"/api/jobs/{job_id}/cancel", headers={"Content-Type": "text/plain"}).status_code == 415
    )
    assert queue.get(job_id).state == "queued"
    assert client.post(f"/api/jobs/{job_id}/cancel", json={}).json()["state"] == "cancelled"


def test_the_bearer_scheme_is_case_insensitive(tmp_path):
    client, _ = lab(tmp_path, Users({"ann-0123456789abcdef": User("ann")}))
    for scheme in ("Bearer", "bearer", "BEARER"):
        answer = client.get("/api/jobs", headers={"Authorization": f"{scheme} ann-0123456789abcdef"})
        assert answer.status_code == 200, scheme
    for wrong in ("Basic ann-0123456789abcdef", "Bearer", "bearerann-0123456789abcdef", ""):
        assert client.get("/api/jobs", headers={"Authorization": wrong}).status_code == 401


def test_an_oversized_program_is_refused_with_its_size_and_the_limit(tmp_path):
    client, queue = lab(tmp_path)
    big = "#" * (MAX_PROGRAM_BYTES + 10) + "\n" + STILL
    answer = client.post("/api/jobs", json={**job(), "program": big})
    assert answer.status_code == 413
    size = len(big.encode())
    assert answer.json()["error"] == f"p.py is {size:,} bytes: a lab server takes at most 1,048,576 (1 MiB)"
    huge = client.post(
        "/api/jobs", content=b"{" + b" " * MAX_BODY_BYTES + b"}", headers={"Content-Type": "application/json"}
    )
    assert huge.status_code == 413 and "the submission is " in huge.json()["error"]
    deep = client.post("/api/jobs", content=b"[" * 100_000, headers={"Content-Type": "application/json"})
    assert deep.status_code == 400 and "not JSON (or nested too deeply)" in deep.json()["error"]
    assert queue.jobs() == []


def test_a_user_past_its_share_gets_429_with_the_reason_an_admin_goes_first(tmp_path):
    users = Users({"ann-0123456789abcdef": User("ann"), "lab-0123456789abcdef": User("lab", admin=True)})
    client, _ = lab(tmp_path, users, FairShare(max_queued=3, per_minute=100))
    ann = {"Authorization": "Bearer ann-0123456789abcdef"}
    admin = {"Authorization": "Bearer lab-0123456789abcdef"}
    ids = [client.post("/api/jobs", json=job(), headers=ann).json()["id"] for _ in range(3)]
    refused = client.post("/api/jobs", json=job(), headers=ann)
    assert refused.status_code == 429
    assert sorted(p.name for p in (tmp_path / "state" / "jobs").iterdir()) == sorted(ids)  # no folder left
    assert refused.json()["error"] == (
        "ann has 3 jobs queued, the most a user may have waiting: submit again once one has started"
    )
    first = client.post("/api/jobs", json=job(), headers=admin).json()
    assert first["position"] == 0 and first["eta_s"] == 0.0 and first["priority"] == 1
    status = client.get(f"/api/jobs/{ids[2]}", headers=ann).json()
    assert status["position"] == 3 and status["eta_s"] == pytest.approx(3 * (60.0 + 15.0))


def test_one_user_s_thirty_queued_jobs_leave_another_s_first_at_position_two_at_most(tmp_path):
    users = Users({"ann-0123456789abcdef": User("ann"), "bo-0123456789abcdefg": User("bo")})
    client, queue = lab(tmp_path, users, FairShare(max_queued=30, per_minute=60))
    ann = {"Authorization": "Bearer ann-0123456789abcdef"}
    for _ in range(30):
        assert client.post("/api/jobs", json=job(), headers=ann).status_code == 201
    queue.claim()  # ann's first is running
    bo = client.post("/api/jobs", json=job(), headers={"Authorization": "Bearer bo-0123456789abcdefg"}).json()
    assert bo["position"] <= 2, bo
    ahead = [j for j in client.get("/api/jobs", headers=ann).json()["jobs"] if j["position"] is not None]
    assert sorted(j["position"] for j in ahead) == [1, *range(3, 31)]  # ann's, round bo's turn
