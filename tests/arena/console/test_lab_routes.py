"""The console's Lab routes (arena.console.lab_panel): the lab server's answers passed on with
their status, a lab that does not answer said so, and the console's own guard over them."""

from __future__ import annotations

import pytest
from starlette.testclient import TestClient

from lab.client import LabClient
from tests.arena.console.test_server import Reader
from tests.emulated_table import free_port
from tests.lab.test_check import head_on
from tests.lab.test_server import Server

STILL = "def step(obs):\n    return {}\n"


def test_without_a_lab_the_routes_say_so_and_the_hello_says_there_is_none(quiet_console):
    client, _ = quiet_console
    answer = client.get("/lab/jobs")
    assert answer.status_code == 404
    assert answer.json() == {"error": "this console has no lab (arena console --lab URL)"}
    with client.websocket_connect("/ws") as socket:
        assert Reader(socket).next("hello")["lab"] is False


def test_a_lab_that_does_not_answer_is_a_502_naming_it_and_the_hello_says_one_is_behind(
    make_console, small_scenario
):
    url = f"http://127.0.0.1:{free_port()}"
    with TestClient(make_console(small_scenario, lab=LabClient(url, timeout_s=5.0))) as client:
        answer = client.get("/lab/jobs")
        with client.websocket_connect("/ws") as socket:
            assert Reader(socket).next("hello")["lab"] is True
    assert answer.status_code == 502
    assert answer.json()["error"].startswith(f"no lab server at {url}")


@pytest.fixture
def lab_server(tmp_path):
    server = Server(tmp_path / "lab").start()
    yield server
    server.stop()


def test_the_lab_s_answers_come_through_with_their_status(make_console, small_scenario, lab_server, tmp_path):
    lab = LabClient(lab_server.url)
    program = tmp_path / "still.py"
    program.write_text(STILL)
    first = lab.submit(program, head_on(tmp_path), {"duration_s": 300.0})["id"]
    second = lab.submit(program, head_on(tmp_path), {"duration_s": 300.0})["id"]
    with TestClient(make_console(small_scenario, lab=lab)) as client:
        jobs = client.get("/lab/jobs").json()["jobs"]
        assert [job["id"] for job in jobs] == [first, second]
        assert jobs[1]["state"] == "queued"
        live = client.get(f"/lab/jobs/{second}/live")
        assert live.status_code == 404 and "has no live view (it is queued" in live.json()["error"]
        assert client.get(f"/lab/jobs/{second}/results").status_code == 409  # not ended yet
        cancelled = client.post(f"/lab/jobs/{second}/cancel")
        assert cancelled.status_code == 200 and cancelled.json()["state"] == "cancelled"
        again = client.post(f"/lab/jobs/{second}/cancel")
        assert again.status_code == 409 and "has ended already (cancelled)" in again.json()["error"]
        assert client.post("/lab/jobs/nope/cancel").json() == {"error": "no job nope"}
        assert client.get("/lab/jobs/..%2F..%2Fetc/live").status_code == 404
        from_elsewhere = client.post(f"/lab/jobs/{first}/cancel", headers={"Sec-Fetch-Site": "cross-site"})
        assert from_elsewhere.status_code == 403  # the console's guard: another site's page
        assert lab.status(first)["cancel_asked"] is False and lab.status(first)["state"] != "cancelled"
        asked = client.post(f"/lab/jobs/{first}/cancel").json()
        assert asked["cancel_asked"] or asked["state"] == "cancelled"
