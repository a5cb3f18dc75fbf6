"""The coordinator's serial port, read so that noise cannot take the frame sync away.

digi-xbee's reader takes any 0x7E as a frame's start and then reads as many
bytes as the two after it say, up to 65,535: one delimiter in line noise
swallows every frame behind it, and a frame that fails its checksum is thrown
away whole, with the real start delimiters inside it. This reader refuses a
length no XBee frame has, checks the checksum itself, and after a false start
looks for the next delimiter among the bytes it had taken, so the next good
frame is never lost; it passes on only the frame types a coordinator sends
this host. What it drops is counted per cause.

A port whose device is gone (unplugged, or the other end of a pseudo-terminal
closed) reports data and gives none, at once and for ever: digi-xbee's reader
logs that and reads again, some 80,000 times a second on one core. This reader
raises :class:`PortGone` instead, once, which ends digi-xbee's reader.
"""

from __future__ import annotations

from collections import Counter

from digi.xbee.exception import TimeoutException
from digi.xbee.models.mode import OperatingMode
from digi.xbee.serial import XBeeSerialPort
from serial import SerialException

START = 0x7E
ESCAPE = 0x7D
MAX_FRAME_DATA = 300
"""Longest frame data an XBee sends (a receive packet of 255 bytes of payload is 267)."""
EXPECTED_TYPES = frozenset({0x88, 0x8A, 0x8B, 0x90, 0x91, 0x97})
"""What a Zigbee coordinator sends this host: AT command responses, modem status, transmit
status, received data (plain and explicit), remote AT responses. digi-xbee's reader stops
for good on some frames of other types (an IP packet with no protocol raises in it)."""


class PortGone(SerialException):
    """The port's device is gone: it reports data and gives none."""


class SyncingSerialPort(XBeeSerialPort):
    def __init__(self, baud_rate: int, port: str, timeout: float = 4.0) -> None:
        super().__init__(baud_rate=baud_rate, port=port, timeout=timeout)
        self._pushback = bytearray()
        self.dropped: Counter[str] = Counter()
        """Frames or false starts dropped: "length" (more than any frame has), "checksum",
        "type" (a frame this host has no use for)."""

    def _byte(self) -> int:
        if self._pushback:
            return self._pushback.pop(0)
        return self.read_byte()

    def _unescaped(self, raw: bytearray, escaped: bool) -> int:
        byte = self._byte()
        raw.append(byte)
        if escaped and byte == ESCAPE:
            nxt = self._byte()
            raw.append(nxt)
            return nxt ^ 0x20
        return byte

    def wait_for_frame(self, operating_mode: OperatingMode) -> bytearray | None:
        """The next frame with a plausible length and a good checksum (unescaped), or None when
        the line is quiet for the read timeout or reading is to stop."""
        self._is_reading = True
        escaped = operating_mode == OperatingMode.ESCAPED_API_MODE
        try:
            while self._is_reading:
                if self._byte() != START:
                    continue
                raw = bytearray()  # what follows the delimiter, as read: rescanned on a false start
                length = (self._unescaped(raw, escaped) << 8) | self._unescaped(raw, escaped)
                if length > MAX_FRAME_DATA or length == 0:
                    self.dropped["length"] += 1
                    self._pushback[:0] = raw
                    continue
                data = bytearray(self._unescaped(raw, escaped) for _ in range(length))
                checksum = self._unescaped(raw, escaped)
                if (sum(data) + checksum) & 0xFF != 0xFF:
                    self.dropped["checksum"] += 1
                    self._pushback[:0] = raw
                    continue
                if data[0] not in EXPECTED_TYPES:
                    self.dropped["type"] += 1
                    continue  # a whole, well-formed frame: its bytes hold no other start
                return bytearray([START, length >> 8, length & 0xFF]) + data + bytearray([checksum])
            return None
        except TimeoutException:
            return None
        except SerialException as exc:
            if "returned no data" not in str(exc):
                raise
            raise PortGone("the port's device is gone (it reports data and gives none)") from None
