"""The emulated table as an unknown table: built as a profile says (its robots' wheels and
motors, its wheel lag, its pose latency) while the host runs the nominal scenario."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from arena.cli import main
from emulation.table import DelayedFrames
from run.wheel_frames import read_wheel_frames
from stack.config import load_config
from tests.emulated_table import free_port


def test_a_frame_leaves_the_camera_its_latency_after_its_exposure():
    frames = DelayedFrames(0.09)
    first, second = np.zeros((2, 2), np.uint8), np.ones((2, 2), np.uint8)
    frames.expose(1.0, first)
    frames.expose(1.0 + 1 / 30, second)
    assert frames.due(1.089) == []
    assert [f is first for f in frames.due(1.09)] == [True]
    assert frames.due(1.12) == []
    assert [f is second for f in frames.due(2.0)] == [True]
    assert frames.due(3.0) == []


def test_without_latency_a_frame_leaves_at_its_exposure():
    frames = DelayedFrames(0.0)
    image = np.zeros((2, 2), np.uint8)
    frames.expose(0.5, image)
    assert frames.due(0.5) == [image]


def test_the_hidden_table_differs_from_the_nominal_one_where_the_profile_says():
    nominal = load_config("hardware_smoke")
    hidden = load_config("hardware_smoke", profile="hidden_table")
    assert nominal.robot.units == {} and nominal.timing.pose_latency_s == 0.0
    assert hidden.robot.motor_time_constant_s == 0.09 and hidden.timing.pose_latency_s == 0.09
    for rid in ("1", "2", "3", "4"):  # a few percent per wheel, as built
        unit = hidden.robot.units[rid]
        assert unit.wheel_radius_m is not None and unit.motor_gain is not None
        rim = np.array(unit.wheel_radius_m) / nominal.robot.wheel_radius_m * np.array(unit.motor_gain)
        assert np.all(np.abs(rim - 1) < 0.06) and np.any(np.abs(rim - 1) > 0.01)


@pytest.mark.realtime
def test_the_host_runs_the_nominal_scenario_on_a_table_built_as_hidden_and_a_fit_finds_it(tmp_path, capsys):
    """``arena hardware emulate --profile hidden_table`` in a process of its own, the host's
    ``arena run --backend hardware`` on the nominal scenario: the run reaches its goals, writes
    its replay on the twin as the radio sent its wheels, and ``arena sysid`` on its folder
    finds the table's 90 ms wheel lag (the host's config says 50 ms) and a latency from
    command to pose past the 90 ms of the camera alone."""
    link, port = tmp_path / "xbee", free_port()
    argv = ["hardware", "emulate", "hardware_smoke", "--profile", "hidden_table", "--link", str(link)]
    argv += ["--camera-port", str(port)]
    emulator = subprocess.Popen([sys.executable, "-m", "arena.cli", *argv], stdout=subprocess.PIPE, text=True)
    try:
        assert emulator.stdout is not None
        printed = [emulator.stdout.readline() for _ in range(3)]
        assert printed[1].startswith("camera:"), printed
        assert "built as hidden_table: 4 robots' own wheels and motors" in printed[2], printed
        assert "wheel lag 90 ms, pose latency 90 ms" in printed[2]
        out = tmp_path / "run"
        code = main(
            ["run", "hardware_smoke", "--backend", "hardware", "--serial", str(link)]
            + ["--camera", f"http://127.0.0.1:{port}/stream.mjpg", "--out", str(out)]
            + ["--no-progress", "--rerun", "off", "--duration", "40"]
        )
        assert code == 0, capsys.readouterr()
    finally:
        emulator.terminate()
        emulator.communicate(timeout=30)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["profile"] is None and summary["backend"] == "hardware"
    # the run's report: the wheel frames the radio handed over, and the replay fed them
    replay = json.loads((out / "replay.json").read_text())
    assert replay["as_sent"] is True and replay["open_loop"]["open_loop_position_rmse_mm"] > 0
    frames = read_wheel_frames(out / "wheel_frames.csv")
    assert all(len(frames[rid].t_s) > 10 for rid in (1, 2))  # (the radio stops every robot it knows)
    capsys.readouterr()
    assert main(["sysid", str(out), "--config", "hardware_smoke", "--json"]) == 0
    fit = json.loads(capsys.readouterr().out)
    for robot in fit["robots"].values():
        assert 0.07 < robot["motor_time_constant_s"] < 0.11, robot
        assert 0.09 < robot["latency_s"] < 0.2, robot
