"""The whole mission through real serial bytes and real JPEG frames, against the emulated table."""

from __future__ import annotations

import json
import time

import pytest

from arena.cli import main
from emulation.table import RealTimeTwin
from stack.config import load_config
from tests.emulated_table import run_smoke_mission

pytestmark = pytest.mark.realtime


@pytest.fixture
def table(tmp_path):
    twin = RealTimeTwin(load_config("hardware_smoke"), tmp_path / "xbee")
    time.sleep(0.2)  # the first frames
    yield twin
    twin.close()


def test_hardware_smoke_reaches_its_goals_through_the_serial_port_and_the_stream(table, tmp_path, capsys):
    code, summary = run_smoke_mission(table, tmp_path / "run", duration_s=40.0)
    assert code == 0, capsys.readouterr()
    assert summary["backend"] == "hardware"
    assert all(robot["reached"] for robot in summary["robots"].values())
    timing = summary["timing"]  # measured on the devices, in the fields the twin's model fills
    assert 0 < timing["control_period_s"] < 0.5 and timing["pose_rate_hz"] > 1
    assert 0 < timing["pose_age_mean_s"] <= timing["pose_age_max_s"]
    assert timing["pose_prediction"] == "wheels" and timing["configured"]["control_period_s"] is None
    assert len(table.world.contacts) == 0  # the emulated table's ground truth
    assert table.emulator.transmits > 100 and table.rejected == 0


def test_hardware_check_reports_each_robot(table, capsys):
    code = main(
        ["hardware", "check", "--serial", str(table.link), "--config", "hardware_smoke", "--wait", "0.5"]
    )
    text = capsys.readouterr().out
    assert "coordinator on" in text and "PAN ID 1234" in text
    assert "robot 1 (0013A20040000011): reachable" in text and "4.20 V (100 %), RSSI -46 dBm" in text
    assert "robots 3, 4: in backend.hardware.xbee.addresses, not in the scenario: not checked" in text
    assert code == 0  # the README's own check against the emulated hardware_smoke table
    # a scenario with four robots on a table with two: robots 3 and 4 do not answer
    code = main(
        ["hardware", "check", "--serial", str(table.link), "--config", "four_robots", "--wait", "0.3"]
    )
    assert "robot 3 (0013A20040000013): UNREACHABLE" in capsys.readouterr().out
    assert code == 1


def test_a_missing_port_or_camera_is_one_line_and_exit_status_2(tmp_path, capsys):
    assert (
        main(
            [
                "run",
                "hardware_smoke",
                "--backend",
                "hardware",
                "--serial",
                str(tmp_path / "none"),
                "--camera",
                "http://127.0.0.1:9/stream.mjpg",
                "--out",
                str(tmp_path),
            ]
        )
        == 2
    )
    assert "camera 'http://127.0.0.1:9/stream.mjpg': cannot open it" in capsys.readouterr().err
    assert main(["run", "hardware_smoke", "--backend", "hardware", "--out", str(tmp_path)]) == 2
    assert "--backend hardware needs --serial PORT and --camera SOURCE" in capsys.readouterr().err


def test_a_coordinator_gone_mid_run_ends_it_in_one_line_with_its_own_status(table, tmp_path):
    """A real process on a real pseudo-terminal whose other end closes once the robots drive."""
    from tests.conftest import run_until_robots_start

    out = tmp_path / "run"
    command = ["run", "hardware_smoke", "--backend", "hardware", "--serial", str(table.link)]
    command += ["--camera", table.url, "--out", str(out), "--no-progress", "--rerun", "off"]
    process = run_until_robots_start([*command, "--duration", "60"])
    table.emulator.close()  # the coordinator is unplugged
    printed, errors = process.communicate(timeout=60)
    assert process.returncode == 3, errors
    assert "coordinator lost at " in printed and "ended by coordinator lost" in printed
    assert len(errors.splitlines()) < 20, errors  # rate-limited: not thousands of lines a second
    summary = json.loads((out / "summary.json").read_text())
    assert summary["ended_by"] == "coordinator lost" and summary["complete"] is False
    assert summary["lost"]["what"] == "coordinator" and "lost" in summary["lost"]["why"]
    assert not any(stop["confirmed"] for stop in summary["stops"].values()), "no coordinator to confirm"
