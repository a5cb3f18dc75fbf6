"""The robot payload protocol: round trips, exact bytes, and every kind of garbled payload."""

from __future__ import annotations

import pytest

from hardware.protocol import (
    BatteryReply,
    BatteryRequest,
    Ping,
    Pong,
    ProtocolError,
    Stop,
    Wheels,
    decode,
    encode,
)


@pytest.mark.parametrize(
    "message",
    [Wheels(7, 120.25, -33.5), Stop(65535), BatteryRequest(1), BatteryReply(2, 3.912), Ping(0), Pong(40000)],
)
def test_every_message_round_trips(message):
    assert decode(encode(message)) == message


def test_the_bytes_are_as_documented():
    assert encode(Wheels(0x0102, 1.5, -1.5)) == bytes([1, 0x01, 0x02, 0x01, 150, 0, 0x6A, 0xFF])
    assert encode(BatteryReply(3, 4.2)) == bytes([1, 0x83, 3, 0, 0x68, 0x10])
    assert encode(Stop(9)) == bytes([1, 0x02, 9, 0])


@pytest.mark.parametrize(
    "payload, message",
    [
        (b"\x01\x01", "payload of 2 bytes is shorter than the 4-byte header"),
        (b"\x02\x01\x00\x00\x00\x00\x00\x00", "protocol version 2, this host speaks version 1"),
        (b"\x01\x7f\x00\x00", "unknown message type 0x7f"),
        (b"\x01\x01\x00\x00\x00", "WHEELS payload of 5 bytes, expected 8"),
        (b"\x01\x02\x00\x00\x00", "STOP payload of 5 bytes, expected 4"),
    ],
)
def test_garbled_payloads_are_refused_with_the_reason(payload, message):
    with pytest.raises(ProtocolError, match=message):
        decode(payload)


def test_values_that_do_not_fit_are_refused_when_encoding():
    with pytest.raises(ProtocolError, match="left_rpm = 400.0 is beyond the protocol's"):
        encode(Wheels(0, 400.0, 0.0))
    with pytest.raises(ProtocolError, match="sequence number 70000 does not fit 16 bits"):
        encode(Ping(70000))
    with pytest.raises(ProtocolError, match="not a protocol message"):
        encode("hello")  # type: ignore[arg-type]
