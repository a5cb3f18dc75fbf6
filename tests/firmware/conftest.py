"""The firmware's pure logic, compiled for the host once per session (skipped without gcc)."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from stack.config import CONFIG_DIR, load_config
from stack.config.schema import ArenaConfig
from tests.firmware.native import Firmware, Link, build, host_compiler


@pytest.fixture(scope="session")
def base_config() -> ArenaConfig:
    return load_config(CONFIG_DIR / "arena.toml")


@pytest.fixture(scope="session")
def firmware(base_config: ArenaConfig, tmp_path_factory: pytest.TempPathFactory) -> Firmware:
    if host_compiler() is None:
        pytest.skip("no gcc on this machine: the firmware's logic cannot be built for the host")
    return Firmware(build(base_config, tmp_path_factory.mktemp("firmware-host")))


@pytest.fixture(params=[False, True], ids=["api", "escaped"])
def escaped(request: pytest.FixtureRequest) -> bool:
    return bool(request.param)


@pytest.fixture
def link(firmware: Firmware, escaped: bool) -> Iterator[Link]:
    robot = Link(firmware, escaped=escaped)
    yield robot
    robot.close()
