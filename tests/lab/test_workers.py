"""Several tables behind one queue: a server that runs no job itself, a twin worker and the
emulated table's worker taking jobs at once, each its own table's (the shipped fleet policy
on the table); a worker killed with SIGKILL mid-job loses no job (its lease, short here,
lapses and another worker runs it); a worker's job is seen live on the server; a cancel
reaches the worker running the job. (The lease's rules on a test's clock, and a
worker back with a stale lease: tests/lab/test_leases.py.)"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

from lab.client import LabClient, LabClientError
from tests.emulated_table import EmulatedTable
from tests.lab.lab_servers import WAIT_S, job_processes, wait_for
from tests.lab.test_check import head_on

FLEET_POLICY = Path(__file__).parents[2] / "lab" / "examples" / "fleet_policy" / "policy.onnx"

LEASE_S = 3.0
"""The server's lease here: a killed worker's job is queued again this long after its last
heartbeat (a worker beats every third of it)."""


class WorkerProcess:
    """``arena lab worker`` in a process of its own, started here; :meth:`ready` waits for
    it (several start at once)."""

    def __init__(self, server: str, name: str, state: Path, *extra: str) -> None:
        self.name, self.state = name, state
        argv = ["lab", "worker", "--server", server, "--name", name, "--state", str(state), "--poll", "0.1"]
        self.process = subprocess.Popen(
            [sys.executable, "-m", "arena.cli", *argv, *extra],
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )

    def ready(self) -> WorkerProcess:
        """Once it says it serves."""
        assert self.process.stdout is not None
        for line in self.process.stdout:
            if line.startswith("lab worker"):
                return self
        raise AssertionError(f"the worker did not start (exit {self.process.wait()})")

    def kill(self) -> None:
        self.process.send_signal(signal.SIGKILL)
        self.process.wait()

    def stop(self) -> str:
        """SIGTERM; what it printed."""
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)
            self.process.wait(timeout=60)
        assert self.process.stdout is not None
        return self.process.stdout.read()


def wait_until(client: LabClient, job_id: str, holds, what: str) -> dict:
    deadline = time.monotonic() + WAIT_S
    while not holds(status := client.status(job_id)):
        assert time.monotonic() < deadline, f"job {job_id}: never {what}: {status}"
        time.sleep(0.05)
    return status


def wait_until_live(client: LabClient, job_id: str, frames: int) -> dict:
    """The job's live view once it has shown ``frames`` frames (on the server's answers)."""
    deadline = time.monotonic() + WAIT_S
    while True:
        try:
            live = client.live(job_id)
            if live["frame"] >= frames:
                return live
        except LabClientError as exc:
            assert exc.status == 404, exc  # no view yet
        assert time.monotonic() < deadline, f"job {job_id}: no live view of {frames} frames"
        time.sleep(0.05)


def test_two_tables_take_jobs_at_once_and_a_killed_worker_loses_none(tmp_path, servers):
    table = EmulatedTable(tmp_path, own_process=True)
    workers: list[WorkerProcess] = []
    try:
        server = servers(tmp_path / "state", "--workers-only", "--lease", str(LEASE_S))
        hardware = ["--backend", "hardware", "--serial", str(table.link), "--camera", table.url]
        workers.append(
            WorkerProcess(server.url, "bench", tmp_path / "bench", *hardware, "--table", "table-1")
        )
        for name in ("twin-a", "twin-b"):
            workers.append(WorkerProcess(server.url, name, tmp_path / name))
        for worker in workers:
            worker.ready()
        client = LabClient(server.url)
        # the shipped fleet policy on the table; its run takes its real time: long enough to
        # run beside the twin's job
        options = {"duration_s": 5.0, "table": "table-1"}
        on_table = client.submit(FLEET_POLICY, "hardware_smoke", options)["id"]
        (tmp_path / "still.py").write_text("def step(obs):\n    return {}\n")
        on_twin = client.submit(
            tmp_path / "still.py", head_on(tmp_path), {"duration_s": 60.0, "table": "twin"}
        )
        # both running at once, each on its own table's worker
        deadline = time.monotonic() + WAIT_S
        while {client.status(on_table)["state"], client.status(on_twin["id"])["state"]} != {"running"}:
            assert time.monotonic() < deadline, (client.status(on_table), client.status(on_twin["id"]))
            time.sleep(0.05)
        assert client.status(on_table)["worker"] == "bench"
        first = client.status(on_twin["id"])["worker"]
        assert first in ("twin-a", "twin-b")
        killed = next(w for w in workers if w.name == first)
        killed.kill()  # SIGKILL mid-job: no word to the server, its lease lapses
        again = wait_until(
            client,
            on_twin["id"],
            lambda s: s["state"] == "running" and s["worker"] != first,
            "running on the other twin worker",
        )
        assert again["attempts"] == 2, again
        # the worker's job seen live on the server, frame after frame
        seen = wait_until_live(client, on_twin["id"], frames=2)
        assert [(r["id"], r["state"]) for r in seen["robots"]] == [(1, "running"), (2, "running")]
        assert client.live_frame(on_twin["id"])[:3] == b"\xff\xd8\xff"  # a JPEG
        deadline = time.monotonic() + WAIT_S
        while job_processes(killed.state):  # its job's process died with it
            assert time.monotonic() < deadline, job_processes(killed.state)
            time.sleep(0.05)
        client.cancel(on_twin["id"])  # the cancel goes to the worker in its next heartbeat
        ended = wait_for(client, on_twin["id"])
        assert (ended["state"], ended["reason"], ended["worker"]) == (
            "cancelled",
            "cancelled by local",
            again["worker"],
        )
        status = wait_for(client, on_table)
        assert status["state"] == "done" and status["worker"] == "bench", status
        out = tmp_path / "results"
        client.results(on_table, out)
        summary = json.loads((out / "results" / "summary.json").read_text())
        assert summary["backend"] == "hardware" and summary["controller"] == "program"
        assert all(stop["confirmed"] for stop in summary["stops"].values())  # every robot stopped, on the air
        assert (out / "results" / "camera.webm").stat().st_size > 0
        assert "job.log" in {p.name for p in out.iterdir()}
        listed = {w["name"]: w["table"] for w in client.workers()}
        assert listed == {"bench": "table-1", "twin-a": "twin", "twin-b": "twin"}
    finally:
        said = [w.stop() for w in workers]
        table_said = table.stop().strip()
    # the job stopped every robot on the air (its summary's stops, confirmed, above); the
    # table's own watchdog may have stopped one mid-run too, its commands late while two
    # twin jobs shared the machine's two cores with it
    assert table_said.startswith("stopped: ") and " 0 bad frames" in table_said, table_said
    assert any(f"job {on_table}: done: hardware_smoke" in s for s in said), said
