"""The firmware in the loop: robot.elf on simavr in the board model, driven through the
robot's XBee line as the coordinator would (conftest.py builds both as ``make firmware``
does)."""

from __future__ import annotations

import subprocess
from collections.abc import Iterator

import pytest

from hardware.firmware_board import BoardError, FirmwareBoard
from hardware.firmware_constants import write_header
from hardware.protocol import BatteryReply, BatteryRequest, Ping, Pong, Stop, Wheels, decode, encode
from hardware.robot_xbee import RobotLine
from hardware.settings import hardware_settings, with_hardware
from tests.firmware.conftest import FIRMWARE


@pytest.fixture
def robot(base_config, loop_build) -> Iterator[tuple[FirmwareBoard, RobotLine]]:
    build = loop_build
    board = FirmwareBoard(base_config, elf=build / "robot.elf", board=build / "board", battery_v=3.9)
    yield board, RobotLine(escaped=hardware_settings(base_config).xbee.api_mode == "escaped")
    board.close()


def mean_rpm(board: FirmwareBoard, seconds: float, step_s: float = 0.01) -> tuple[float, float]:
    left = right = 0.0
    n = round(seconds / step_s)
    for _ in range(n):
        state = board.run(step_s)
        left += state.left.rpm
        right += state.right.rpm
    return left / n, right / n


@pytest.mark.parametrize("left, right", [(80.0, -40.0), (-120.0, 25.0)])
def test_a_wheels_frame_turns_each_wheel_at_its_rpm(robot, left, right):
    board, line = robot
    board.send(line.to_robot(encode(Wheels(1, left, right))))
    board.run(0.3)  # settle (under the watchdog)
    measured = mean_rpm(board, 0.15)
    assert measured[0] == pytest.approx(left, rel=0.03)
    assert measured[1] == pytest.approx(right, rel=0.03)


def test_a_setpoint_over_the_motor_limit_is_clipped_to_it(robot, base_config):
    board, line = robot
    board.set_battery(5.0)  # a supply on which the motor could pass 150 RPM (166 at full duty)
    board.send(line.to_robot(encode(Wheels(1, 300.0, -200.0))))
    board.run(0.4)
    left, right = mean_rpm(board, 0.1)
    limit = base_config.robot.max_wheel_rpm
    assert left == pytest.approx(limit, rel=0.02) and right == pytest.approx(-limit, rel=0.02)
    assert board.state.left.duty < 1.0


def test_a_cell_too_weak_for_the_setpoint_drives_at_full_duty(robot):
    board, line = robot
    board.set_battery(4.2)  # 150 RPM at 4.5 V: at most 140 at 4.2 V
    board.send(line.to_robot(encode(Wheels(1, 150.0, 150.0))))
    board.run(0.4)
    assert board.state.left.duty == board.state.right.duty == 1.0
    assert mean_rpm(board, 0.1)[0] == pytest.approx(150.0 * 4.2 / 4.5, rel=0.02)


def on_the_line_s(frame: bytes, base_config) -> float:
    """How long a frame takes on the robot's serial line (8N1: ten bits a byte)."""
    return len(frame) * 10 / hardware_settings(base_config).firmware.xbee_baud


def first_stop_s(board: FirmwareBoard, within_s: float, step_s: float = 0.001) -> float:
    """Simulated time at which both wheels' drive is first off, stepping ``step_s``."""
    end = board.state.time_s + within_s
    while board.state.time_s < end:
        state = board.run(step_s)
        if state.left.duty == 0.0 and state.right.duty == 0.0:
            return state.time_s
    raise AssertionError(f"the wheels still driven {within_s} s on")


def test_a_silent_host_is_stopped_by_the_watchdog(robot, base_config):
    board, line = robot
    watchdog_s = base_config.robot.firmware_watchdog_s
    period_s = 1.0 / hardware_settings(base_config).firmware.pid_rate_hz
    frame = line.to_robot(encode(Wheels(1, 100.0, 100.0)))
    board.send(frame)
    applied_s = board.state.time_s + on_the_line_s(frame, base_config)
    board.run(watchdog_s - 0.02)
    assert board.state.left.rpm == pytest.approx(100.0, rel=0.05)
    stopped_s = first_stop_s(board, 0.1)
    assert watchdog_s - period_s <= stopped_s - applied_s <= watchdog_s + period_s + 0.001
    board.run(0.2)  # braked: the motor's own lag
    assert abs(board.state.left.rpm) < 1.0 and abs(board.state.right.rpm) < 1.0


def test_commands_in_time_keep_it_driving(robot, base_config):
    board, line = robot
    for seq in range(1, 21):  # 2 s of commands every 0.1 s
        board.send(line.to_robot(encode(Wheels(seq, 60.0, 60.0))))
        board.run(0.1)
    assert board.state.left.rpm == pytest.approx(60.0, rel=0.05)


def test_stop_brakes_at_once(robot, base_config):
    board, line = robot
    board.send(line.to_robot(encode(Wheels(1, 100.0, -100.0))))
    board.run(0.3)
    frame = line.to_robot(encode(Stop(2)))
    board.send(frame)
    sent_s = board.state.time_s
    # when its last byte is in, not at the next tick of the loop
    assert first_stop_s(board, 0.05) - sent_s <= on_the_line_s(frame, base_config) + 0.001
    board.run(0.2)
    assert abs(board.state.left.rpm) < 1.0 and abs(board.state.right.rpm) < 1.0


@pytest.mark.parametrize("volts", [3.6, 3.9, 4.2])
def test_a_battery_request_reads_the_adc(robot, base_config, volts):
    board, line = robot
    board.set_battery(volts)
    board.run(0.35)  # two whole averages of 16 readings, one per tick
    board.send(line.to_robot(encode(BatteryRequest(9))))
    board.run(0.02)
    (reply,) = [decode(p) for p in line.from_robot(board.take_sent())]
    fw = hardware_settings(base_config).firmware
    count_v = fw.adc_reference_v / 1024 / fw.battery_divider  # one ADC count [V]
    assert isinstance(reply, BatteryReply) and reply.seq == 9
    assert reply.volts == pytest.approx(volts, abs=1.5 * count_v)


def test_a_ping_is_answered_and_garbage_is_not(robot):
    board, line = robot
    board.send(
        b"\x00\x7e\x00\x05\x90\x01\x02" + line.to_robot(b"\x01\x7f\x00\x00") + line.to_robot(encode(Ping(7)))
    )
    board.run(0.03)
    assert [decode(p) for p in line.from_robot(board.take_sent())] == [Pong(7)]


def test_a_missing_build_is_named(base_config, tmp_path):
    with pytest.raises(BoardError, match="is not built: run make firmware"):
        FirmwareBoard(base_config, elf=tmp_path / "robot.elf")


def test_a_flood_of_frames_neither_stalls_the_wheels_nor_resets_the_chip(robot):
    # more PINGs than the line can answer (a PONG is longer than a PING): some are dropped
    # when the receive buffer is full, but the wheel loop and the chip's watchdog keep going
    board, line = robot
    board.send(line.to_robot(encode(Wheels(1, 80.0, 80.0))))
    board.run(0.2)
    board.send(b"".join(line.to_robot(encode(Ping(seq))) for seq in range(2, 42)))
    board.send(line.to_robot(encode(Wheels(42, 60.0, 60.0))))
    board.run(0.45)
    pongs = [decode(p) for p in line.from_robot(board.take_sent())]
    assert line.bad_frames == 0
    assert 30 <= len(pongs) <= 40
    assert [p.seq for p in pongs] == sorted(p.seq for p in pongs)
    assert board.state.left.rpm == pytest.approx(60.0, rel=0.05)  # the last command, and no reset


def test_an_escaped_build_reads_and_writes_escaped_frames(base_config, tmp_path_factory, loop_build):
    # the robots' modules in AP=2: backend.hardware.xbee.api_mode = "escaped" is baked into the image
    config = with_hardware(base_config, xbee={"api_mode": "escaped"})
    folder = tmp_path_factory.mktemp("firmware-escaped")
    write_header(config, folder / "config.h", "escaped")
    make = ["make", "-C", str(FIRMWARE), f"BUILD={folder}", "all"]
    result = subprocess.run(make, capture_output=True, text=True, check=False)
    assert result.returncode == 0, result.stdout + result.stderr
    line = RobotLine(escaped=True)
    with FirmwareBoard(config, elf=folder / "robot.elf", board=loop_build / "board", battery_v=3.9) as board:
        # every field with bytes the line escapes: seq 0x7D7E, 0x1311; 49.89 RPM = 0x137D
        board.send(line.to_robot(encode(Ping(0x7D7E))))
        board.send(line.to_robot(encode(Wheels(0x1311, 49.89, 50.0))))
        board.run(0.3)
        sent = board.take_sent()
        assert 0x7D in sent[1:]  # escaped on the way out too
        assert [decode(p) for p in line.from_robot(sent)] == [Pong(0x7D7E)]
        assert board.state.left.rpm == pytest.approx(49.89, rel=0.05)
