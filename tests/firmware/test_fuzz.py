"""The radio fuzz corpus: 100,000 seeded frames, good, refused and broken, through the
firmware's whole radio path (frames, payloads, the window, answers). It must not crash, and
must do exactly what a reference reading of the XBee framing and hardware/protocol.py does:
every command the reference applies, and none that it does not. In escaped mode no broken
frame is applied; in API mode only those the XBee's 8-bit checksum cannot tell (a handful)."""

from __future__ import annotations

import random
from dataclasses import dataclass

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
from tests.firmware.frames import transmit_frame
from tests.firmware.native import Answered, Applied

FRAMES = 50_000
"""Per mode: the corpus is this many frames in API mode and as many escaped."""
SPECIAL = (0x7E, 0x7D, 0x11, 0x13)
MAX_FRAME_DATA = 48
MAX_LINE_FRAME = 300
"""A longer length is no frame the module sends: a false start."""
BATTERY_MV = 3873
LIMIT = 15000
COORDINATOR64 = bytes.fromhex("0013A20040000001")


def checksum(data: bytes) -> int:
    return 0xFF - (sum(data) & 0xFF)


def escape(raw: bytes, escaped: bool) -> bytes:
    """Escape everything after the start byte (AP=2)."""
    if not escaped:
        return raw
    out = bytearray(raw[:1])
    for b in raw[1:]:
        if b in SPECIAL:
            out += bytes([0x7D, b ^ 0x20])
        else:
            out.append(b)
    return bytes(out)


def raw_frame(data: bytes) -> bytes:
    return bytes([0x7E, len(data) >> 8, len(data) & 0xFF]) + data + bytes([checksum(data)])


def receive_data(payload: bytes) -> bytes:
    """From the coordinator: its 64-bit address, 16-bit address 0, acknowledged."""
    return bytes([0x90]) + COORDINATOR64 + b"\x00\x00\x01" + payload


@dataclass
class Corpus:
    stream: bytes
    broken: int
    """Broken frames in it: WHEELS with an odd left centi-RPM, then damaged."""


def corpus(seed: int, escaped: bool) -> Corpus:
    rng = random.Random(seed)
    parts: list[bytes] = []
    seq = 0
    broken = 0

    def next_seq() -> int:
        return (seq + rng.randint(-8, 30)) % 65536

    for _ in range(FRAMES):
        roll = rng.random()
        if roll < 0.55:  # a good command
            seq = next_seq()
            kind = rng.random()
            if kind < 0.7:
                # even centi-RPM: broken frames carry odd ones
                left, right = (2 * rng.randint(-16383, 16383) for _ in range(2))
                message = Wheels(seq, left / 100, right / 100)
            elif kind < 0.8:
                message = Stop(seq)
            elif kind < 0.9:
                message = BatteryRequest(seq)
            else:
                message = Ping(seq)
            parts.append(escape(raw_frame(receive_data(encode(message))), escaped))
        elif roll < 0.65:  # a good frame with a payload the robot refuses
            n = rng.choice([0, 1, 3, 5, 6, 7, 9, 12, 30])
            payload = bytearray(rng.randrange(256) for _ in range(n))
            if n >= 2:
                payload[0] = rng.choice([1, 1, 0, 2, 255])
                payload[1] = rng.choice([0x01, 0x02, 0x03, 0x04, 0x83, 0x84, 0x00, 0x7E])
            parts.append(escape(raw_frame(receive_data(bytes(payload))), escaped))
        elif roll < 0.70:  # another API frame: modem status, transmit status, AT response, ...
            api_id = rng.choice([0x8A, 0x8B, 0x88, 0x91, 0x97, 0x10])
            data = bytes([api_id]) + bytes(rng.randrange(256) for _ in range(rng.randrange(0, 20)))
            parts.append(escape(raw_frame(data), escaped))
        else:  # a broken frame: a WHEELS with an odd tag, then damaged
            broken += 1
            tag = 2 * rng.randint(-7400, 7400) + 1
            raw = bytearray(raw_frame(receive_data(encode(Wheels(next_seq(), tag / 100, 0.0)))))
            damage = rng.random()
            if damage < 0.3:  # the checksum wrong
                raw[-1] = (raw[-1] + rng.randint(1, 255)) & 0xFF
                line = escape(bytes(raw), escaped)
            elif damage < 0.6:  # a data byte changed (the checksum must catch it)
                at = rng.randrange(3, len(raw) - 1)
                raw[at] = (raw[at] + rng.randint(1, 255)) & 0xFF
                line = escape(bytes(raw), escaped)
            elif damage < 0.8:  # cut short
                line = escape(bytes(raw), escaped)[: rng.randrange(1, len(raw))]
            elif damage < 0.9:  # the length wrong
                raw[2] = (raw[2] + rng.randint(1, 40)) & 0xFF
                line = escape(bytes(raw), escaped)
            elif escaped:  # noise on the line, start bytes and escapes included
                line = bytes(rng.choice([*SPECIAL, rng.randrange(256)]) for _ in range(rng.randrange(1, 12)))
            else:  # noise; rarely a start byte (a false start's length swallows up to 64 KiB)
                line = bytes(rng.randrange(256) for _ in range(rng.randrange(1, 12)))
            parts.append(line)
    return Corpus(b"".join(parts), broken)


def reference(stream: bytes, escaped: bool) -> list[Applied | Answered]:
    """The framing as the XBee documents it, read byte by byte, and the payload by
    hardware/protocol.py; the window as the emulated table applies it."""
    events: list[Applied | Answered] = []
    state, unescape, length, data = "start", False, 0, bytearray()
    last: int | None = None
    for i, b in enumerate(stream):
        if escaped:
            if b == 0x7E:
                state, unescape = "high", False
                continue
            if state == "start":
                continue
            if b == 0x7D and not unescape:
                unescape = True
                continue
            if unescape:
                b ^= 0x20
                unescape = False
        if state == "start":
            if b == 0x7E:
                state = "high"
        elif state == "high":
            length, state = b << 8, "low"
        elif state == "low":
            length |= b
            data = bytearray()
            state = "data" if 0 < length <= MAX_LINE_FRAME else "start"
        elif state == "data":
            data.append(b)
            if len(data) == length:
                state = "sum"
        else:
            state = "start"
            if b != checksum(bytes(data)) or len(data) > MAX_FRAME_DATA:
                continue
            if data[0] != 0x90 or len(data) < 12 or data[9:11] != b"\x00\x00":
                continue
            try:
                message = decode(bytes(data[12:]))
            except ProtocolError:
                continue
            if isinstance(message, Wheels | Stop):
                if last is not None and 0 < (last - message.seq) % 65536 < 32768:
                    continue
                last = message.seq
                left, right = (
                    (round(message.left_rpm * 100), round(message.right_rpm * 100))
                    if isinstance(message, Wheels)
                    else (0, 0)
                )
                events.append(
                    Applied(i, message.seq, max(-LIMIT, min(LIMIT, left)), max(-LIMIT, min(LIMIT, right)))
                )
            elif isinstance(message, BatteryRequest):
                events.append(
                    Answered(
                        i,
                        transmit_frame(encode(BatteryReply(message.seq, BATTERY_MV / 1000)), escaped=escaped),
                    )
                )
            elif isinstance(message, Ping):
                events.append(Answered(i, transmit_frame(encode(Pong(message.seq)), escaped=escaped)))
    return events


@pytest.mark.parametrize("seed", [38])
def test_the_fuzz_corpus_does_what_the_reference_does(link, escaped, seed):
    fuzz = corpus(seed, escaped)
    events = link.feed(fuzz.stream, battery_mv=BATTERY_MV)
    expected = reference(fuzz.stream, escaped)
    assert len(events) == len(expected)
    for ours, theirs in zip(events, expected, strict=True):
        assert ours == theirs
    applied = [e for e in events if isinstance(e, Applied)]
    assert len(applied) > FRAMES * 0.2  # most good commands are taken, in order
    broken_applied = [e for e in applied if e.left_centi_rpm % 2]
    if escaped:
        # a start byte always starts a frame: a frame cut short never borrows the next
        # frame's start byte for its checksum
        assert broken_applied == [], "a broken frame was applied"
    else:
        # without escapes the 8-bit checksum is all there is: a frame cut just before its
        # checksum takes the next start byte for it, and 1 in 256 of those passes
        assert len(broken_applied) <= fuzz.broken // 1000
    assert sum(isinstance(e, Answered) for e in events) > FRAMES * 0.05
