"""The AVR build: warnings as errors, flash and static RAM within the budget (the same build
as ``make firmware``, into a temporary folder)."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

from hardware.firmware_constants import write_header

FIRMWARE = Path(__file__).resolve().parents[2] / "firmware"
FLASH_BUDGET, RAM_BUDGET = 28 * 1024, 1536

pytestmark = pytest.mark.skipif(
    shutil.which("avr-gcc") is None or shutil.which("make") is None,
    reason="no avr-gcc (Debian's gcc-avr and avr-libc) or make: the firmware cannot be built here",
)


def make(build: Path, *extra: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        ["make", "-C", str(FIRMWARE), f"BUILD={build}", *extra], capture_output=True, text=True, check=False
    )


@pytest.fixture(scope="module")
def built(base_config, tmp_path_factory) -> tuple[Path, str]:
    build = tmp_path_factory.mktemp("firmware-avr")
    write_header(base_config, build / "config.h", "the tests' config")
    result = make(build)
    assert result.returncode == 0, result.stdout + result.stderr
    return build, result.stdout


def test_the_firmware_builds_within_its_budget(built):
    build, output = built
    text, data, bss = (int(v) for v in re.search(r"^\s*(\d+)\s+(\d+)\s+(\d+)\s+\d+", output, re.M).groups())
    assert text + data <= FLASH_BUDGET
    assert data + bss <= RAM_BUDGET
    summary = f"flash {text + data} of {FLASH_BUDGET} bytes, static RAM {data + bss} of {RAM_BUDGET} bytes"
    assert summary in output


def test_the_hex_is_intel_hex_of_the_whole_image(built):
    build, output = built
    lines = (build / "robot.hex").read_text().split()
    assert all(line.startswith(":") for line in lines)
    assert lines[-1] == ":00000001FF"
    payload = sum(int(line[1:3], 16) for line in lines if line[7:9] == "00")
    text, data = (int(v) for v in re.search(r"^\s*(\d+)\s+(\d+)", output, re.M).groups())
    assert payload == text + data


def test_a_firmware_over_budget_fails_the_build(built):
    build, _ = built
    result = make(build, "size", "FLASH_BUDGET=1024")
    assert result.returncode != 0
    assert "over budget" in result.stdout


def test_the_build_refuses_to_run_without_its_generated_header(tmp_path):
    result = make(tmp_path)
    assert result.returncode != 0
    assert "run make firmware at the top level" in result.stdout
