"""The firmware built once per session: its pure logic for the host (skipped without gcc), and
robot.elf with the board model for the loop (skipped without avr-gcc or libsimavr-dev)."""

from __future__ import annotations

import shutil
import subprocess
from collections.abc import Iterator
from pathlib import Path

import pytest

from hardware.firmware_constants import write_header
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


FIRMWARE = Path(__file__).resolve().parents[2] / "firmware"


@pytest.fixture(scope="session")
def loop_build(base_config: ArenaConfig, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """robot.elf and the board model, built as ``make firmware`` builds them, in a folder of
    the session's; skips where the toolchain or libsimavr-dev is missing."""
    if shutil.which("avr-gcc") is None or shutil.which("gcc") is None:
        pytest.skip("no avr-gcc or gcc: the firmware cannot run in the loop here")
    if not Path("/usr/include/simavr/sim_avr.h").is_file():
        pytest.skip("no libsimavr-dev: the board model cannot be built here")
    folder = tmp_path_factory.mktemp("firmware-loop")
    write_header(base_config, folder / "config.h", "the tests' config")
    result = subprocess.run(
        ["make", "-C", str(FIRMWARE), f"BUILD={folder}", "all", "board"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    return folder
