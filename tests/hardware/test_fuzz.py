"""The host survives any bytes: every payload decodes or is refused with a cause, and a line
full of broken frames leaves the radio in frame sync, its reader alive and every fault counted.
(A 100,000-input run of both is ``python bench/bench_fuzz_radio.py``.)"""

from __future__ import annotations

import random

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hardware.emulator import CoordinatorEmulator
from hardware.line_faults import KINDS, faults, flush, receive_frame
from hardware.protocol import BatteryReply, Message, ProtocolError, Wheels, decode, encode
from hardware.xbee_radio import XBeeRadio
from stack.messages import WheelCommand
from tests.hardware.test_xbee_radio import ADDRESS_OF, RADIO, XBEE, Robots, wait_for


@settings(max_examples=3000, deadline=None)
@given(st.binary(max_size=40))
def test_every_payload_decodes_or_is_refused_with_a_cause(data):
    try:
        message = decode(data)
    except ProtocolError as exc:
        assert exc.cause in {"short", "version", "type", "length"}
    else:
        assert isinstance(message, Message)
        assert decode(encode(message)) == message


@settings(max_examples=500, deadline=None)
@given(st.integers(0, 0xFFFF), st.floats(-300, 300), st.floats(-300, 300))
def test_wheel_commands_survive_the_round_trip_to_a_hundredth_of_an_rpm(seq, left, right):
    back = decode(encode(Wheels(seq, left, right)))
    assert back.seq == seq
    half = 0.005 + 1e-9  # rounded to the hundredth
    assert back.left_rpm == pytest.approx(left, abs=half)
    assert back.right_rpm == pytest.approx(right, abs=half)


@pytest.mark.realtime
def test_a_line_of_broken_frames_leaves_the_radio_in_sync(tmp_path):
    robots = Robots()
    emulator = CoordinatorEmulator(tmp_path / "xbee", robots, delay_s=0.0)
    radio = XBeeRadio(str(emulator.link), RADIO, XBEE)
    addresses = [bytes.fromhex(a) for a in ADDRESS_OF.values()]
    try:
        kinds = {}
        for kind, raw in faults(random.Random(7), addresses, 2000):
            kinds[kind] = kinds.get(kind, 0) + 1
            emulator.inject(raw)
        emulator.inject(flush())
        # the reader thread took all of it and still answers: a command out, a reply back
        radio.send_wheels([WheelCommand(1, 12.0, -12.0)])
        assert wait_for(lambda: robots.wheels[1] == (12.0, -12.0), timeout_s=10.0)
        # and a robot's reply, after one more burst of noise, reaches the host
        emulator.inject(flush())
        emulator.inject(receive_frame(addresses[0], encode(BatteryReply(9, 3.9))))
        batteries = []
        assert wait_for(lambda: bool(batteries.extend(radio.poll().batteries) or batteries), timeout_s=10.0)
        assert batteries and batteries[0].volts == pytest.approx(3.9)
        assert radio.lost() is None
        assert radio.bad_frames > 100, radio.faults
        assert sum(n for cause, n in radio.faults.items() if cause.startswith("bad payload")) > 100
        assert set(kinds) == set(KINDS)
        assert radio.device._packet_listener.is_running(), "digi-xbee's reader is still up"
    finally:
        radio.close()
        emulator.close()
