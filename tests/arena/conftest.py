"""A Ray head for the tests that send work to a cluster's address (``--ray ADDRESS``): started
once (``ray start --head --block``, as a cluster's would be) and stopped with its own processes
only (a ``ray stop`` would end every Ray process of the machine). Newer Ray releases start a head
with token authentication on: the head and the drivers share a token made for the session,
as a cluster's nodes share one (``RAY_AUTH_TOKEN_PATH``)."""

from __future__ import annotations

import secrets
import shutil
import socket
import subprocess
import sys
import threading
from collections.abc import Iterator
from pathlib import Path

import pytest

RAY_START_S = 180.0
"""The longest the head may take to start, on a loaded machine."""


@pytest.fixture(scope="session")
def ray_head(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    """The address of a Ray head of two CPUs on this machine."""
    pytest.importorskip("ray")
    ray_cli = shutil.which("ray") or str(Path(sys.executable).with_name("ray"))
    token = tmp_path_factory.mktemp("ray") / "auth_token"
    token.write_text(secrets.token_hex(32))
    token.chmod(0o600)
    with pytest.MonkeyPatch.context() as env:
        env.setenv("RAY_AUTH_TOKEN_PATH", str(token))  # Ray without token authentication reads none
        yield from _head(ray_cli)


def _head(ray_cli: str) -> Iterator[str]:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    head = subprocess.Popen(
        [ray_cli, "start", "--head", "--block", "--port", str(port), "--num-cpus", "2"]
        # no dashboard, and no log monitor (a process of its own): the drivers take no logs
        + ["--include-dashboard", "false", "--include-log-monitor", "false", "--disable-usage-stats"],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    told = threading.Event()
    said: list[str] = []

    def read() -> None:  # to its end, so that the head never blocks on a full pipe
        assert head.stdout is not None
        for line in head.stdout:
            said.append(line)
            if "Ray runtime started" in line:
                told.set()
        told.set()  # it ended without starting

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    try:
        told.wait(RAY_START_S)
        assert any("Ray runtime started" in line for line in said) and head.poll() is None, (
            "the Ray head did not start:\n" + "".join(said[-20:])
        )
        yield f"127.0.0.1:{port}"
    finally:
        head.terminate()
        head.wait(timeout=120)
