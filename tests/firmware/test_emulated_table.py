"""The emulated table with every robot on its firmware (``arena hardware emulate --firmware``):
the host's own radio, check and mission through the serial line to the firmware in simavr,
whose boards' wheels turn the twin's."""

from __future__ import annotations

import time

import numpy as np
import pytest

from arena.cli import main
from emulation.table import RealTimeTwin
from hardware.settings import hardware_settings
from hardware.xbee_radio import XBeeRadio
from stack.config import load_config
from stack.messages import WheelCommand
from tests.emulated_table import run_smoke_mission

pytestmark = pytest.mark.realtime


def wait_for(condition, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.01)
    return False


@pytest.fixture
def table(tmp_path, loop_build):
    twin = RealTimeTwin(load_config("hardware_smoke"), tmp_path / "xbee", firmware=loop_build / "robot.elf")
    time.sleep(0.2)  # the first frames
    yield twin
    twin.close()


def test_the_check_reaches_each_robots_firmware(table, capsys):
    code = main(
        ["hardware", "check", "--serial", str(table.link), "--config", "hardware_smoke", "--wait", "2"]
    )
    text = capsys.readouterr().out
    assert code == 0, text
    for rid in (1, 2):
        # the battery as the firmware's ADC reads the twin's full cell through the divider
        line = next(line for line in text.splitlines() if line.strip().startswith(f"robot {rid} "))
        assert "reachable" in line and ("4.19 V" in line or "4.20 V" in line), line


def test_a_silent_host_leaves_the_robots_standing_by_the_firmwares_watchdog(table):
    config = load_config("hardware_smoke")
    radio = XBeeRadio(str(table.link), config.radio, hardware_settings(config).xbee)
    try:
        for _ in range(20):  # 0.4 s of commands, then silence (as a host killed)
            radio.send_wheels([WheelCommand(1, 60.0, 60.0)])
            time.sleep(0.02)
        assert table.fleet is not None
        assert wait_for(lambda: table.fleet.wheel_rpm()[1][0] > 50.0, timeout_s=5.0)
        moving = table.truth()[0, :2].copy()
        fleet = table.fleet
        assert wait_for(lambda: max(map(abs, fleet.wheel_rpm()[1])) < 0.5, timeout_s=10.0)
        stopped = table.truth()[0, :2].copy()
        assert np.linalg.norm(stopped - moving) > 0.002  # it drove, in the twin, on the board's wheels
        time.sleep(0.3)
        assert np.linalg.norm(table.truth()[0, :2] - stopped) < 0.001  # and stands
    finally:
        radio.close()


def test_the_smoke_mission_reaches_its_goals_on_the_firmware(table, tmp_path, capsys):
    code, summary = run_smoke_mission(table, tmp_path / "run", duration_s=60.0)
    assert code == 0, capsys.readouterr()
    assert all(robot["reached"] for robot in summary["robots"].values())
    assert len(table.world.contacts) == 0
    assert table.fleet is not None and table.fleet.max_lag_s < 0.5  # the boards kept up with the wall clock
