"""The firmware's payload decode and encode against hardware/protocol.py."""

from __future__ import annotations

import random

import pytest

from hardware.protocol import (
    BatteryReply,
    BatteryRequest,
    MessageType,
    Ping,
    Pong,
    ProtocolError,
    Stop,
    Wheels,
    decode,
    encode,
)

REPLIES = (MessageType.BATTERY_REPLY, MessageType.PONG)
"""Robot -> host: a robot refuses them as of a type it does not take."""


@pytest.mark.parametrize(
    "message",
    [Wheels(7, 120.25, -33.5), Wheels(65535, -327.67, 327.67), Stop(0), BatteryRequest(40000), Ping(65535)],
)
def test_what_the_host_encodes_the_firmware_decodes(firmware, message):
    status, decoded = firmware.decode(encode(message))
    assert status == "ok"
    assert decoded.type == encode(message)[1]
    assert decoded.seq == message.seq
    if isinstance(message, Wheels):
        assert decoded.left_centi_rpm == round(message.left_rpm * 100)
        assert decoded.right_centi_rpm == round(message.right_rpm * 100)


@pytest.mark.parametrize("seq, millivolts", [(0, 0), (3, 4200), (65535, 3600), (513, 65535)])
def test_what_the_firmware_answers_the_host_decodes(firmware, seq, millivolts):
    assert decode(firmware.battery_reply(seq, millivolts)) == BatteryReply(seq, millivolts / 1000)
    assert firmware.battery_reply(seq, millivolts) == encode(BatteryReply(seq, millivolts / 1000))
    assert decode(firmware.pong(seq)) == Pong(seq)
    assert firmware.pong(seq) == encode(Pong(seq))


@pytest.mark.parametrize(
    "payload, status",
    [
        (b"", "short"),
        (b"\x01\x01\x00", "short"),
        (b"\x02\x01\x00\x00\x00\x00\x00\x00", "version"),
        (b"\x00\x02\x00\x00", "version"),
        (b"\x01\x7f\x00\x00", "type"),
        (b"\x01\x83\x00\x00\x00\x00", "type"),  # a reply is no command for a robot
        (b"\x01\x84\x00\x00", "type"),
        (b"\x01\x01\x00\x00\x00", "length"),
        (b"\x01\x01\x00\x00\x00\x00\x00\x00\x00", "length"),
        (b"\x01\x02\x00\x00\x00", "length"),
        (b"\x01\x04\x00", "short"),
    ],
)
def test_a_wrong_payload_is_refused_for_the_reason_the_host_gives(firmware, payload, status):
    assert firmware.decode(payload)[0] == status
    if status != "type" or payload[1] not in (0x83, 0x84):
        with pytest.raises(ProtocolError) as raised:
            decode(payload)
        assert raised.value.cause == status


def test_random_payloads_get_the_hosts_verdict(firmware):
    rng = random.Random(38)
    kinds = [int(k) for k in MessageType] + [0x00, 0x05, 0x7F, 0xFF]
    for _ in range(20_000):
        n = rng.choice([0, 2, 3, 4, 5, 6, 7, 8, 9, 12])
        payload = bytearray(rng.randrange(256) for _ in range(n))
        if n >= 2:
            payload[0] = rng.choice([1, 1, 1, 0, 2])
            payload[1] = rng.choice(kinds)
        status, message = firmware.decode(bytes(payload))
        if n >= 4 and payload[0] == 1 and payload[1] in REPLIES:
            assert status == "type", bytes(payload).hex()  # whatever its length
            continue
        try:
            expected = decode(bytes(payload))
        except ProtocolError as exc:
            assert status == exc.cause, bytes(payload).hex()
            continue
        assert status == "ok", bytes(payload).hex()
        assert message.seq == expected.seq
        if isinstance(expected, Wheels):
            assert (message.left_centi_rpm / 100, message.right_centi_rpm / 100) == (
                expected.left_rpm,
                expected.right_rpm,
            )
