"""The lab's fixtures: lab servers, each stopped after its test."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.lab.lab_servers import Server


@pytest.fixture
def servers():
    started: list[Server] = []

    def make(state: Path, *extra: str) -> Server:
        server = Server(state, *extra).start()
        started.append(server)
        return server

    yield make
    for server in started:
        server.stop()
