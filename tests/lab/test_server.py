"""The lab server on the twin: programs submitted, checked, run and their results fetched;
hostile programs fail with their reason and the next job runs; a server killed with SIGKILL
mid-job loses nothing; tokens keep users to their own jobs. (A job on the emulated table
runs through a worker: tests/lab/test_workers.py.)"""

from __future__ import annotations

import json
import subprocess
import sys
import time

import pytest

from lab.client import LabClient, LabClientError
from lab.job import job_folder
from tests.lab.lab_servers import WAIT_S, Server, job_processes, wait_for
from tests.lab.onnx_models import steer_to_goal
from tests.lab.test_check import EXAMPLE, head_on

__all__ = ["Server", "wait_for"]  # the console's tests take them from here


@pytest.fixture(scope="module")
def shared(tmp_path_factory):
    """One server for the tests that need no server of their own (no users file, no
    restart): each waits for its own jobs' ends, so each finds the queue empty."""
    server = Server(tmp_path_factory.mktemp("lab") / "state").start()
    yield server
    server.stop()


ARENA_LAB = [sys.executable, "-m", "arena.cli", "lab"]


HOSTILE = "def step(obs):\n    while True:\n        pass\n"
"""A program whose step never returns: its job's processes (the check's and the run's) are
ended by the lab's side. (Every kind of hostile program's verdict, the sandbox's refusals
among them, is asserted on a program's process in tests/lab/test_process.py: the serial
ports and /dev/ptmx, a fork, a number past float range, a reply nested too deeply, its
writer killed at once.)"""


def test_a_hostile_program_fails_with_its_reason_and_the_next_job_runs(tmp_path, shared):
    """A hostile program's job fails with the program's verdict, and the next job runs: the
    example's, its files, its video, its summary and its live view; the first submitted with
    ``arena lab submit``, the next one's ``status`` and ``results`` taken with the CLI, as a
    user types them."""
    server = shared
    client = LabClient(server.url)
    (tmp_path / "loop.py").write_text(HOSTILE)
    submitted = subprocess.run(
        [*ARENA_LAB, "submit", str(tmp_path / "loop.py"), head_on(tmp_path), "--duration", "5"]
        + ["--server", server.url, "--json"],
        capture_output=True,
        text=True,
        timeout=60,
        check=True,
    )
    hostile = json.loads(submitted.stdout)
    assert hostile["state"] == "queued" and hostile["position"] == 0
    job_id = client.submit(EXAMPLE, head_on(tmp_path), {"duration_s": 40.0})["id"]
    assert client.status(job_id)["position"] == 1
    failed = wait_for(client, hostile["id"])
    assert failed["state"] == "failed", failed
    assert "step(obs) took longer than its 100 ms" in failed["reason"]
    status = wait_for(client, job_id)
    assert status["state"] == "done", status
    assert "2/2 robots reached their goals" in status["reason"] and "0 contacts" in status["reason"]
    said = subprocess.run(
        [*ARENA_LAB, "status", job_id, "--server", server.url],
        capture_output=True,
        text=True,
        timeout=60,
        check=True,
    )
    assert said.stdout == f"job {job_id}: done: {status['reason']}\n"
    assert said.stdout.startswith(f"job {job_id}: done: head_on: 2/2 robots reached their goals in ")
    out = tmp_path / "r"
    fetched = subprocess.run(
        [*ARENA_LAB, "results", job_id, "--server", server.url, "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=60,
        check=True,
    )
    assert f"into {out}/" in fetched.stdout and (out / "results" / "summary.json").exists()
    names = {p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file()}
    assert {"program.py", "check.json", "results/summary.json", "results/output.txt"} <= names
    assert {
        "results/robot_1.csv",
        "results/table.png",
        "results/recording.rrd",
        "results/camera.webm",
    } <= names
    again = tmp_path / "again"  # the client's own fetch: the same files
    assert {p.relative_to(again).as_posix() for p in client.results(job_id, again)} == names
    import cv2

    video = cv2.VideoCapture(str(out / "results" / "camera.webm"))
    frames = []
    while (frame := video.read())[0]:
        frames.append(frame[1].shape)
    assert frames[0] == (360, 640, 3)  # the 1280 x 720 camera, scaled to 640 wide
    simulated = json.loads((out / "results" / "summary.json").read_text())["duration_s"]
    # every third camera frame: the video as long as the run (a frame the encoder dropped,
    # behind on a loaded machine, has its place held by the one before)
    assert simulated * 30 / 3 - 1 <= len(frames) <= simulated * 30 / 3 + 1
    summary = json.loads((out / "results" / "summary.json").read_text())
    assert summary["controller"] == "program" and summary["safety_filter"] == "barriers"
    # a program has no heading setpoint: its figures of one are left out (null), not 0.0
    assert summary["robots"]["1"]["max_heading_error_deg"] is None
    assert json.loads((out / "check.json").read_text())["passed"] is True
    assert "driving robots (1, 2)" in (out / "results" / "output.txt").read_text()
    live = client.live(job_id)  # the live view's last: every robot home, a frame drawn
    assert [(r["id"], r["state"]) for r in live["robots"]] == [(1, "done"), (2, "done")]
    assert live["frame"] > 0 and client.live_frame(job_id)[:3] == b"\xff\xd8\xff"  # a JPEG
    refused = subprocess.run(  # an error with --json: one JSON object on stdout too
        [*ARENA_LAB, "submit", str(EXAMPLE), str(tmp_path / "nope.toml"), "--server", server.url, "--json"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    said_so = f"{tmp_path / 'nope.toml'}: no such scenario file"
    assert refused.returncode == 2 and said_so in refused.stderr
    assert json.loads(refused.stdout) == {"error": said_so}


def test_on_the_twin_a_check_that_fails_halts_the_run_beside_it(tmp_path, shared):
    """A twin server checks and runs at once; this program fails only in its check (it tells
    the two apart by its niceness: the check runs at nice 10), and only after a while, so the
    run is going."""
    server = shared
    client = LabClient(server.url)
    program = tmp_path / "late.py"
    program.write_text(
        "import os\n"
        "def step(obs):\n"
        "    if os.getpriority(os.PRIO_PROCESS, 0) >= 10 and obs.t_s > 2.0:\n"
        "        raise RuntimeError('only in the check')\n"
        "    return {}\n"
    )
    job = client.submit(program, head_on(tmp_path), {"duration_s": 600.0})
    status = wait_for(client, job["id"])
    assert status["state"] == "failed", status
    assert status["reason"].startswith("the check failed: episode 0:"), status
    assert "RuntimeError: only in the check" in status["reason"]
    out = tmp_path / "results"
    names = {p.relative_to(out).as_posix() for p in client.results(job["id"], out)}
    assert "check.json" in names and not any(n.startswith("results/") for n in names), names
    assert "the run was halted: the check failed" in (out / "job.log").read_text()


def test_a_server_killed_mid_job_loses_nothing(tmp_path, servers):
    state = tmp_path / "state"
    server = servers(state)
    client = LabClient(server.url)
    # short runs: the first need only be running when its server dies (on the twin a job is
    # running from its start), and each done in the end
    first = client.submit(EXAMPLE, head_on(tmp_path), {"duration_s": 3.0})["id"]
    second = client.submit(EXAMPLE, head_on(tmp_path), {"duration_s": 2.0})["id"]
    wait_for(client, first, ("running",))
    server.kill()  # SIGKILL: no chance to tidy up
    # what a first attempt may leave (a fault of the lab's own writes error.txt): not the
    # results of the attempt after it
    leftover = job_folder(state, first) / "results" / "error.txt"
    leftover.parent.mkdir(parents=True, exist_ok=True)
    leftover.write_text("the first attempt's traceback")
    server = servers(state)
    client = LabClient(server.url)
    again = client.status(first)
    assert again["state"] in ("queued", "checking", "running") and again["attempts"] >= 1
    assert client.status(second)["state"] in ("queued", "checking", "running")
    done = wait_for(client, first)
    assert done["state"] == "done" and done["attempts"] == 2, done
    assert not leftover.exists()
    assert (job_folder(state, first) / "results" / "summary.json").is_file()
    finished = wait_for(client, second)
    assert finished["state"] == "done", finished
    # the first server's job process stopped with its server: none is left driving (the last
    # job's may still be leaving, having recorded its end)
    deadline = time.monotonic() + WAIT_S
    while job_processes(state):
        assert time.monotonic() < deadline, job_processes(state)
        time.sleep(0.1)


def test_users_see_their_own_jobs_and_an_admin_may_cancel_any(tmp_path, servers):
    users = tmp_path / "users.toml"
    users.write_text(
        '[users.ann]\ntoken = "ann-0123456789abcdef"\n'
        '[users.bo]\ntoken = "bo-0123456789abcdefg"\n'
        '[users.lab]\ntoken = "lab-0123456789abcdef"\nadmin = true\n'
    )
    server = servers(tmp_path / "state", "--users", str(users), "--allow-weaker-sandbox")
    ann = LabClient(server.url, "ann-0123456789abcdef")
    bo = LabClient(server.url, "bo-0123456789abcdefg")
    admin = LabClient(server.url, "lab-0123456789abcdef")
    with pytest.raises(LabClientError, match="401: a valid token is needed"):
        LabClient(server.url).jobs()
    with pytest.raises(LabClientError, match="401"):
        LabClient(server.url, "ann-0123456789abcdeX").jobs()
    (tmp_path / "slow.py").write_text("def step(obs):\n    return {}\n")
    running = ann.submit(tmp_path / "slow.py", head_on(tmp_path), {"duration_s": 600.0})["id"]
    queued = ann.submit(tmp_path / "slow.py", head_on(tmp_path), {"duration_s": 5.0})["id"]
    with pytest.raises(LabClientError, match=f"404: no job {queued}"):
        bo.status(queued)
    with pytest.raises(LabClientError, match="404"):
        bo.cancel(queued)
    assert [j["id"] for j in bo.jobs()] == [] and len(admin.jobs()) == 2
    assert admin.cancel(queued)["state"] == "cancelled"
    wait_for(ann, running, ("running",))
    admin.cancel(running)
    ended = wait_for(ann, running)
    assert ended["state"] == "cancelled" and ended["reason"] == "cancelled by lab", ended
    with pytest.raises(LabClientError, match="409: job .* has ended already"):
        ann.cancel(running)


def test_a_trained_policy_is_checked_run_and_its_results_come_back(tmp_path, shared):
    server = shared
    client = LabClient(server.url)
    model = steer_to_goal(tmp_path / "policy.onnx")
    (tmp_path / "policy.toml").write_text('env = "Navigate-v0"\n')
    job = client.submit(model, head_on(tmp_path), {"duration_s": 40.0})
    status = wait_for(client, job["id"])
    assert status["state"] == "done", status
    assert "2/2 robots reached their goals" in status["reason"] and "0 contacts" in status["reason"]
    out = tmp_path / "results"
    names = {p.relative_to(out).as_posix() for p in client.results(job["id"], out)}
    assert {"program.onnx", "program.toml", "check.json", "results/summary.json"} <= names
    assert (out / "program.onnx").read_bytes() == model.read_bytes()
    assert json.loads((out / "check.json").read_text())["robots_home"] == 2


def test_a_policy_without_a_good_manifest_is_refused(tmp_path, shared):
    server = shared
    client = LabClient(server.url)
    model = steer_to_goal(tmp_path / "policy.onnx")
    before = client.jobs()
    with pytest.raises(LabClientError, match="no manifest policy.toml beside policy.onnx"):
        client.submit(model, head_on(tmp_path))
    (tmp_path / "policy.toml").write_text('env = "Pong-v5"\n')
    with pytest.raises(LabClientError, match="400: manifest: env: 'Pong-v5'"):
        client.submit(model, head_on(tmp_path))
    body = {"program_name": "policy.onnx", "program": "not base64!", "manifest": 'env = "Navigate-v0"\n'}
    with pytest.raises(LabClientError, match="400: program: a policy's model must come in base64"):
        client._call("POST", "/api/jobs", {**body, "scenario": head_on(tmp_path)})
    with pytest.raises(LabClientError, match="400: program_name 'run.sh'"):
        client._call("POST", "/api/jobs", {**body, "program_name": "run.sh", "scenario": "four_robots"})
    assert client.jobs() == before  # nothing queued


def test_a_bad_submission_is_refused_with_its_reason(tmp_path, shared):
    server = shared
    client = LabClient(server.url)
    before = client.jobs()
    with pytest.raises(LabClientError, match="400: .*no_such_scenario"):
        client.submit(EXAMPLE, "no_such_scenario")
    with pytest.raises(LabClientError, match="400: episodes: 99, expected 1 to 20"):
        client.submit(EXAMPLE, head_on(tmp_path), {"episodes": 99})
    with pytest.raises(LabClientError, match="400: unknown job option"):
        client.submit(EXAMPLE, head_on(tmp_path), {"speed": 3})
    with pytest.raises(LabClientError, match="404: no job nope"):
        client.status("nope")
    shadow = client._call  # a path on the server, as a scenario: refused unread
    with pytest.raises(LabClientError, match="400: scenario '/etc/shadow': a shipped scenario's name"):
        shadow("POST", "/api/jobs", {"program_name": "p.py", "program": "", "scenario": "/etc/shadow"})
    with pytest.raises(LabClientError, match="400: the uploaded scenario sets \\[robot\\]"):
        (tmp_path / "fast.toml").write_text("[robot]\nmax_wheel_rpm = 1000.0\n[scenario]\nname = 'fast'\n")
        client.submit(EXAMPLE, str(tmp_path / "fast.toml"))
    big = tmp_path / "big.py"
    big.write_text("#" * (1 << 21) + "\n")
    with pytest.raises(
        LabClientError, match="big.py is 2,097,153 bytes: a lab server takes at most 1,048,576"
    ):
        client.submit(big, "maze")
    assert client.jobs() == before  # nothing queued


def test_a_cross_site_text_plain_post_is_refused_by_a_server_without_users(tmp_path, shared):
    """What a page of another site can send without asking: a text/plain POST, with the
    browser's Origin and Sec-Fetch-Site. The server takes no token here, so only these say
    it is not its own page's."""
    import http.client

    server = shared
    before = LabClient(server.url).jobs()
    body = json.dumps({"program_name": "p.py", "program": "def step(obs):\n    return {}\n"})
    connection = http.client.HTTPConnection("127.0.0.1", server.port, timeout=60)
    connection.request(
        "POST",
        "/api/jobs",
        body,
        {"Content-Type": "text/plain", "Origin": "http://evil.example", "Sec-Fetch-Site": "cross-site"},
    )
    answer = connection.getresponse()
    assert answer.status == 403
    assert json.loads(answer.read()) == {"error": "another site's page may not use this lab server"}
    connection.close()
    assert LabClient(server.url).jobs() == before  # nothing queued


def test_serving_beyond_this_machine_needs_a_users_file(tmp_path):
    result = subprocess.run(
        [sys.executable, "-m", "arena.cli", "lab", "serve", "--host", "0.0.0.0", "--state", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert (
        result.returncode == 2
        and "--host 0.0.0.0: any address but this machine's needs --users" in result.stderr
    )
