"""The lab server for tests: ``arena lab serve`` in a process of its own on a free port,
and waits on its jobs' states (on the server's answers, never on a fixed time)."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

from lab.client import LabClient, LabClientError
from lab.queue import FINAL
from tests.emulated_table import free_port

WAIT_S = 300.0
"""The longest a test waits for a job's state to change (a safety net: it waits on the
server's answers, never on a fixed time)."""


class Server:
    """``arena lab serve`` in a process of its own, on a free port."""

    def __init__(self, state: Path, *extra: str) -> None:
        self.state, self.extra = state, extra
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.process: subprocess.Popen[str] | None = None

    def start(self) -> Server:
        self.process = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "arena.cli",
                "lab",
                "serve",
                "--state",
                str(self.state),
                "--port",
                str(self.port),
                *self.extra,
            ],
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        assert self.process.stdout is not None
        for line in self.process.stdout:
            if line.startswith("lab server on"):
                break
        else:
            raise AssertionError(f"the lab server did not start (exit {self.process.wait()})")
        deadline = time.monotonic() + 60
        while True:  # uvicorn binds just after the line: any answer (401 too) means it is up
            try:
                LabClient(self.url).jobs()
                return self
            except LabClientError as exc:
                if not str(exc).startswith("no lab server"):
                    return self
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.05)

    def kill(self) -> None:
        assert self.process is not None
        self.process.send_signal(signal.SIGKILL)
        self.process.wait()

    def stop(self) -> None:
        """SIGTERM, as a service manager stops it; a server still there a minute later is
        killed and the test fails."""
        if self.process is not None and self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)
            try:
                self.process.wait(timeout=60)
            except subprocess.TimeoutExpired:
                self.kill()
                raise AssertionError("the lab server did not stop on SIGTERM") from None


def wait_for(client: LabClient, job_id: str, states: tuple[str, ...] = FINAL) -> dict:
    deadline = time.monotonic() + WAIT_S
    while True:
        status = client.status(job_id)
        if status["state"] in states:
            return status
        assert time.monotonic() < deadline, f"job {job_id} still {status['state']}"
        time.sleep(0.1)


def job_processes(state: Path) -> list[int]:
    """Processes running a job of this state folder."""
    found = []
    for entry in Path("/proc").iterdir():
        try:
            command = (entry / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if b"lab.job" in command and str(state).encode() in command:
            found.append(int(entry.name))
    return found
