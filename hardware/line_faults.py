"""What a noisy serial line can carry to the host, seeded: broken frames and payloads for the
radio's fuzz test and benchmark (the host must survive every one and keep its frame sync).

Each fault is raw bytes as they would arrive from the coordinator, in API mode
(AP = 1): receive frames (0x90) with random payloads from known and unknown
addresses, frames with a bad checksum, truncated frames, frames of unexpected
types and of expected types with random bodies, random bytes with start
delimiters among them, and over-long lengths.
"""

from __future__ import annotations

import random
from collections.abc import Iterator, Sequence

START = 0x7E
KINDS = ("payload", "checksum", "truncated", "type", "typed", "garbage", "length")
EXPECTED = (0x88, 0x8A, 0x8B, 0x90, 0x91, 0x97)
"""The frame types a coordinator sends the host ("typed" faults are these with random bodies)."""


def frame(data: bytes) -> bytes:
    """An API frame around ``data``: delimiter, length, data, checksum."""
    return bytes([START, len(data) >> 8, len(data) & 0xFF]) + data + bytes([0xFF - (sum(data) & 0xFF)])


def receive_frame(address: bytes, payload: bytes) -> bytes:
    """A receive packet (0x90) from the 64-bit ``address`` carrying ``payload``."""
    return frame(bytes([0x90]) + address + b"\xff\xfe" + b"\x01" + payload)


def faults(rng: random.Random, addresses: Sequence[bytes], count: int) -> Iterator[tuple[str, bytes]]:
    """``count`` (kind, bytes) pairs, a kind of :data:`KINDS` each."""
    for _ in range(count):
        kind = rng.choice(KINDS)
        address = rng.choice(addresses) if rng.random() < 0.8 else rng.randbytes(8)
        payload = rng.randbytes(rng.randint(0, 16))
        good = receive_frame(address, payload)
        if kind == "payload":
            yield kind, good
        elif kind == "checksum":
            yield kind, good[:-1] + bytes([(good[-1] + rng.randint(1, 255)) & 0xFF])
        elif kind == "truncated":
            yield kind, good[: rng.randint(1, len(good) - 1)]
        elif kind == "type":
            yield kind, frame(bytes([rng.randint(0, 255)]) + rng.randbytes(rng.randint(0, 24)))
        elif kind == "typed":
            yield kind, frame(bytes([rng.choice(EXPECTED)]) + rng.randbytes(rng.randint(0, 24)))
        elif kind == "garbage":
            noise = bytearray(rng.randbytes(rng.randint(1, 40)))
            for _ in range(rng.randint(0, 3)):
                noise[rng.randrange(len(noise))] = START
            yield kind, bytes(noise)
        else:
            declared = rng.randint(100, 400)
            yield kind, bytes([START, declared >> 8, declared & 0xFF]) + rng.randbytes(rng.randint(0, 30))


def flush() -> bytes:
    """Bytes with no delimiter, longer than any length :func:`faults` declares: whatever frame
    the reader was in the middle of ends, and it looks for the next delimiter."""
    return bytes(420)
