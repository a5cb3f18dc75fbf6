"""The firmware's rules (docs/protocol.md): the sequence window, STOP, the motor limit, the
watchdog, and the answers, through the robot's whole radio path."""

from __future__ import annotations

import random

import pytest

from hardware.protocol import BatteryReply, BatteryRequest, Ping, Pong, Stop, Wheels, encode
from hardware.settings import hardware_settings
from tests.firmware.frames import command, receive_frame, transmit_frame
from tests.firmware.native import Answered, Applied


def older(seq: int, last: int) -> bool:
    """The rule as the emulated table applies it (emulation/table.py)."""
    return 0 < (last - seq) % 65536 < 32768


@pytest.mark.parametrize(
    "seq, last",
    [(0, 0), (0, 1), (1, 0), (65535, 0), (0, 65535), (0, 32767), (0, 32768), (0, 32769), (40000, 7232)],
)
def test_the_window_at_its_edges(firmware, seq, last):
    assert bool(firmware.lib.seq_is_older(seq, last)) == older(seq, last)


def test_the_window_on_random_pairs(firmware):
    rng = random.Random(2)
    for _ in range(50_000):
        seq, last = rng.randrange(65536), rng.randrange(65536)
        assert bool(firmware.lib.seq_is_older(seq, last)) == older(seq, last), (seq, last)


def applied(events):
    return [(e.seq, e.left_centi_rpm, e.right_centi_rpm) for e in events if isinstance(e, Applied)]


def test_an_older_wheels_is_ignored_and_a_newer_one_taken(link, escaped):
    stream = b"".join(
        command(m, escaped=escaped)
        for m in [Wheels(10, 50.0, 60.0), Wheels(9, 1.0, 1.0), Wheels(10, 70.0, 80.0), Wheels(11, -5.0, 5.0)]
    )
    assert applied(link.feed(stream)) == [(10, 5000, 6000), (10, 7000, 8000), (11, -500, 500)]
    assert link.commands.stale == 1


def test_the_window_wraps_around(link, escaped):
    stream = command(Wheels(65535, 10.0, 10.0), escaped=escaped) + command(
        Wheels(0, 20.0, 20.0), escaped=escaped
    )
    stream += command(Wheels(65534, 30.0, 30.0), escaped=escaped)
    assert applied(link.feed(stream)) == [(65535, 1000, 1000), (0, 2000, 2000)]


def test_setpoints_are_clipped_to_the_motor_limit(link, escaped, base_config):
    limit = round(base_config.robot.max_wheel_rpm * 100)
    stream = command(Wheels(1, 327.67, -200.0), escaped=escaped) + command(
        Wheels(2, 149.99, -150.0), escaped=escaped
    )
    assert applied(link.feed(stream)) == [(1, limit, -limit), (2, 14999, -15000)]
    assert link.lib.clip_centi_rpm(-32768) == -limit


def test_stop_zeroes_both_wheels_at_once_and_asks_for_the_brake(link, escaped):
    link.feed(command(Wheels(1, 100.0, 100.0), escaped=escaped))
    assert not link.take_brake()
    assert applied(link.feed(command(Stop(2), escaped=escaped))) == [(2, 0, 0)]
    assert link.take_brake()
    assert not link.take_brake()  # taken


def test_an_older_stop_is_ignored(link, escaped):
    # the newest command wins, as on the emulated table: the host's stop_all numbers its
    # STOPs after every WHEELS it sent
    link.feed(command(Wheels(5, 100.0, 100.0), escaped=escaped))
    assert applied(link.feed(command(Stop(4), escaped=escaped))) == []
    assert not link.take_brake()
    assert list(link.commands.setpoint_centi_rpm) == [10000, 10000]


def test_the_watchdog_stops_a_robot_whose_host_fell_silent(link, escaped, base_config):
    ticks = round(base_config.robot.firmware_watchdog_s * hardware_settings(base_config).firmware.pid_rate_hz)
    link.feed(command(Wheels(1, 100.0, -100.0), escaped=escaped))
    assert link.tick(ticks - 1) == 0
    assert list(link.commands.setpoint_centi_rpm) == [10000, -10000]
    assert link.tick() == 1
    assert list(link.commands.setpoint_centi_rpm) == [0, 0]
    assert link.commands.watchdog_stops == 1
    assert link.tick(3 * ticks) == 0  # fires once per silence


def test_every_command_feeds_the_watchdog(link, escaped, base_config):
    ticks = round(base_config.robot.firmware_watchdog_s * hardware_settings(base_config).firmware.pid_rate_hz)
    for seq in range(1, 6):
        link.feed(command(Wheels(seq, 30.0, 30.0), escaped=escaped))
        assert link.tick(ticks - 1) == 0
    link.feed(command(Stop(6), escaped=escaped))
    assert link.tick(ticks - 1) == 0
    assert link.tick() == 1
    assert link.commands.watchdog_stops == 0  # it was standing already


def test_a_stale_command_does_not_feed_the_watchdog(link, escaped, base_config):
    ticks = round(base_config.robot.firmware_watchdog_s * hardware_settings(base_config).firmware.pid_rate_hz)
    link.feed(command(Wheels(100, 30.0, 30.0), escaped=escaped))
    link.tick(ticks - 1)
    link.feed(command(Wheels(99, 30.0, 30.0), escaped=escaped))
    assert link.tick() == 1


def test_after_the_watchdog_a_restarted_host_is_heard(link, escaped, base_config):
    ticks = round(base_config.robot.firmware_watchdog_s * hardware_settings(base_config).firmware.pid_rate_hz)
    link.feed(command(Wheels(30000, 30.0, 30.0), escaped=escaped))
    link.tick(ticks)
    assert applied(link.feed(command(Wheels(1, 40.0, 40.0), escaped=escaped))) == [(1, 4000, 4000)]


def test_battery_request_and_ping_are_answered_at_once(link, escaped):
    events = link.feed(command(BatteryRequest(77), escaped=escaped), battery_mv=3912)
    assert events == [
        Answered(events[0].at_byte, transmit_frame(encode(BatteryReply(77, 3.912)), escaped=escaped))
    ]
    (pong,) = link.feed(command(Ping(65535), escaped=escaped))
    assert isinstance(pong, Answered)
    assert pong.frame == transmit_frame(encode(Pong(65535)), escaped=escaped)


def test_requests_do_not_touch_the_wheels_or_the_window(link, escaped):
    link.feed(command(Wheels(10, 30.0, 30.0), escaped=escaped))
    link.feed(command(Ping(3), escaped=escaped) + command(BatteryRequest(2), escaped=escaped))
    assert link.commands.last_seq == 10
    assert list(link.commands.setpoint_centi_rpm) == [3000, 3000]


def test_refused_payloads_are_counted_by_reason(link, escaped):
    stream = b"".join(
        receive_frame(p, escaped=escaped)
        for p in [
            b"\x01",
            b"\x02\x01\x00\x00",
            b"\x01\x7f\x00\x00",
            b"\x01\x01\x00\x00\x00",
            b"\x01\x84\x00\x00",
        ]
    )
    assert link.feed(stream) == []
    assert [link.dropped(s) for s in ("short", "version", "type", "length")] == [1, 1, 2, 1]


def test_only_the_coordinator_is_obeyed(link, escaped, firmware):
    from digi.xbee.models.address import XBee16BitAddress, XBee64BitAddress
    from digi.xbee.models.mode import OperatingMode
    from digi.xbee.packets.common import ReceivePacket

    other = ReceivePacket(
        XBee64BitAddress.from_hex_string("0013A20040000012"),
        XBee16BitAddress.from_hex_string("3F2A"),
        0x01,
        rf_data=bytearray(encode(Wheels(1, 50.0, 50.0))),
        op_mode=OperatingMode.ESCAPED_API_MODE if escaped else OperatingMode.API_MODE,
    )
    assert link.feed(bytes(other.output(escaped=escaped))) == []
    assert firmware.lib.shim_link_not_coordinator(link.handle) == 1
