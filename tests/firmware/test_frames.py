"""The firmware's XBee frames against digi-xbee's own: parsing, escapes, checksums, the 0x10."""

from __future__ import annotations

import random

import pytest
from digi.xbee.models.mode import OperatingMode
from digi.xbee.models.status import ModemStatus
from digi.xbee.packets.aft import ApiFrameType
from digi.xbee.packets.base import XBeeAPIPacket
from digi.xbee.packets.common import ModemStatusPacket, TransmitPacket
from digi.xbee.packets.factory import build_frame

from tests.firmware.frames import receive_frame, transmit_frame

SPECIAL = bytes([0x7E, 0x7D, 0x11, 0x13])


def test_a_receive_packet_parses_to_its_frame_data(firmware, escaped):
    payload = bytes([1, 1, 0x7E, 0x7D, 0x11, 0x13, 0x00, 0xFF])
    stream = receive_frame(payload, escaped=escaped)
    frames = firmware.parse(stream, escaped=escaped)
    assert len(frames) == 1
    assert frames[0][0] == 0x90
    assert frames[0][12:] == payload  # after id, 64-bit and 16-bit source, options


def test_escaped_mode_escapes_every_special_byte_on_the_line(firmware):
    frame = firmware.encode_transmit(SPECIAL * 2, escaped=True)
    body = frame[1:]
    assert not any(b in body for b in (0x7E, 0x11, 0x13))
    assert body.count(0x7D) >= len(SPECIAL) * 2  # each special byte sent as 0x7D, byte ^ 0x20
    assert firmware.parse(frame, escaped=True)  # and it reads back (the parser is symmetric)


@pytest.mark.parametrize("seed", range(20))
def test_random_payloads_round_trip_through_digi_frames(firmware, escaped, seed):
    rng = random.Random(seed)
    payloads = [
        bytes(rng.choice([*SPECIAL, rng.randrange(256)]) for _ in range(rng.randrange(0, 30)))
        for _ in range(20)
    ]
    stream = b"".join(receive_frame(p, escaped=escaped) for p in payloads)
    frames = firmware.parse(stream, escaped=escaped)
    assert [f[12:] for f in frames] == payloads


def test_the_transmit_request_is_digi_xbees_to_the_coordinator(firmware, escaped):
    payload = bytes([1, 0x83, 0x7E, 0x11, 0x13, 0x7D])
    ours = firmware.encode_transmit(payload, escaped=escaped)
    assert ours == transmit_frame(payload, escaped=escaped)
    raw = XBeeAPIPacket.unescape_data(bytearray(ours)) if escaped else bytearray(ours)
    packet = build_frame(raw, OperatingMode.API_MODE)
    assert isinstance(packet, TransmitPacket)
    assert packet.get_frame_type() == ApiFrameType.TRANSMIT_REQUEST
    assert str(packet.x64bit_dest_addr) == "0000000000000000"
    assert str(packet.x16bit_dest_addr) == "FFFE"
    assert packet.frame_id == 0  # no transmit status back to the robot
    assert bytes(packet.rf_data) == payload


def test_a_payload_too_long_to_send_is_refused(firmware):
    assert firmware.encode_transmit(bytes(16), escaped=False) != b""
    assert firmware.encode_transmit(bytes(17), escaped=False) == b""


def test_a_wrong_checksum_drops_the_frame_and_the_next_one_reads(firmware, escaped):
    good = receive_frame(b"\x01\x04\x05\x00", escaped=escaped)
    bad = bytearray(good)
    bad[-1] ^= 0x01 if bad[-1] not in (0x7E ^ 0x01, 0x7D ^ 0x01, 0x11 ^ 0x01, 0x13 ^ 0x01) else 0x40
    frames = firmware.parse(bytes(bad) + good, escaped=escaped)
    assert [f[12:] for f in frames] == [b"\x01\x04\x05\x00"]


def test_a_changed_data_byte_fails_the_checksum(firmware, escaped):
    good = receive_frame(b"\x01\x01\x00\x00\x10\x00\x20\x00", escaped=escaped)
    for at in range(3, len(good) - 1):
        bad = bytearray(good)
        bad[at] = 0x55 if bad[at] != 0x55 else 0x56
        assert firmware.parse(bytes(bad), escaped=escaped) == [], f"byte {at} changed, frame taken"


def test_a_frame_longer_than_the_buffer_is_read_to_its_end_and_dropped(firmware, escaped):
    long_one = receive_frame(bytes(100), escaped=escaped)
    good = receive_frame(b"\x01\x04\x01\x00", escaped=escaped)
    frames = firmware.parse(long_one + good, escaped=escaped)
    assert [f[12:] for f in frames] == [b"\x01\x04\x01\x00"]


def test_garbage_before_a_frame_is_skipped(firmware, escaped):
    garbage = bytes([0x00, 0x55, 0xAA, 0x90, 0x10])
    good = receive_frame(b"\x01\x04\x01\x00", escaped=escaped)
    assert [f[12:] for f in firmware.parse(garbage + good, escaped=escaped)] == [b"\x01\x04\x01\x00"]


def test_in_escaped_mode_a_start_byte_cuts_a_frame_short(firmware):
    good = receive_frame(b"\x01\x04\x01\x00", escaped=True)
    cut = good[: len(good) // 2]
    assert [f[12:] for f in firmware.parse(cut + good, escaped=True)] == [b"\x01\x04\x01\x00"]


def test_in_api_mode_a_cut_frame_swallows_what_follows_up_to_its_length(firmware):
    # without escapes a 0x7E may be data: the parser cannot resynchronise inside a frame,
    # and the checksum then refuses the mixture
    good = receive_frame(b"\x01\x04\x01\x00", escaped=False)
    cut = good[:10]
    frames = firmware.parse(cut + good + good, escaped=False)
    assert [f[12:] for f in frames] == [b"\x01\x04\x01\x00"]


def test_a_zero_length_is_no_frame(firmware, escaped):
    good = receive_frame(b"\x01\x04\x01\x00", escaped=escaped)
    assert [f[12:] for f in firmware.parse(b"\x7e\x00\x00" + good, escaped=escaped)] == [b"\x01\x04\x01\x00"]


def test_other_frame_types_are_parsed_and_not_taken_for_commands(firmware, link, escaped):
    status = bytes(
        ModemStatusPacket(ModemStatus.COORDINATOR_STARTED, op_mode=OperatingMode.API_MODE).output(
            escaped=escaped
        )
    )
    assert firmware.parse(status, escaped=escaped)[0][0] == 0x8A
    assert link.feed(status) == []
    assert link.other_frames == 1
