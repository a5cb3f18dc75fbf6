"""The robot's XBee module seen from its microcontroller: the serial line of the robot end.

What the coordinator sends a robot arrives on the robot's line as a 0x90 Receive Packet
from the coordinator (16-bit address 0); what the robot's firmware writes there is a 0x10
Transmit Request, whose payload the module sends to the coordinator. :class:`RobotLine`
builds the first and cuts the second out of the byte stream, escaped or not (AP=2 or 1),
with digi-xbee's packet classes; only the stream is cut into frames here.
"""

from __future__ import annotations

import logging

from digi.xbee.exception import InvalidPacketException
from digi.xbee.models.address import XBee16BitAddress, XBee64BitAddress
from digi.xbee.models.mode import OperatingMode
from digi.xbee.packets.aft import ApiFrameType
from digi.xbee.packets.common import ReceivePacket
from digi.xbee.packets.factory import build_frame

log = logging.getLogger(__name__)

START, ESCAPE = 0x7E, 0x7D


class RobotLine:
    """Frames on the robot's serial line, for a coordinator at ``coordinator64``."""

    def __init__(self, *, escaped: bool, coordinator64: str = "0013A20040000001") -> None:
        self.escaped = escaped
        self.mode = OperatingMode.ESCAPED_API_MODE if escaped else OperatingMode.API_MODE
        self._coordinator = XBee64BitAddress.from_hex_string(coordinator64)
        self._buffer = bytearray()
        self.bad_frames = 0
        """Frames from the robot that were broken or not a Transmit Request."""

    def to_robot(self, payload: bytes) -> bytes:
        """The bytes the module puts on the line for a payload from the coordinator."""
        packet = ReceivePacket(
            self._coordinator,
            XBee16BitAddress.COORDINATOR_ADDRESS,
            0x01,
            rf_data=bytearray(payload),
            op_mode=self.mode,
        )
        return bytes(packet.output(escaped=self.escaped))

    def from_robot(self, data: bytes) -> list[bytes]:
        """The payloads of the Transmit Requests that ``data`` completes (a frame may span
        calls)."""
        self._buffer += data
        payloads: list[bytes] = []
        while True:
            raw = self._next_frame()
            if raw is None:
                return payloads
            try:
                packet = build_frame(raw, OperatingMode.API_MODE)
            except InvalidPacketException as exc:
                self.bad_frames += 1
                log.warning("robot line: a broken frame from the robot: %s", exc)
                continue
            if packet.get_frame_type() != ApiFrameType.TRANSMIT_REQUEST:
                self.bad_frames += 1
                continue
            payloads.append(bytes(packet.rf_data or b""))

    def _next_frame(self) -> bytearray | None:
        """The next whole frame, unescaped, taken off the buffer; None until one is whole."""
        start = self._buffer.find(START)
        if start < 0:
            self._buffer.clear()
            return None
        del self._buffer[:start]
        raw = bytearray([START])
        at = 1
        while True:
            if len(raw) >= 3 and len(raw) == 4 + ((raw[1] << 8) | raw[2]):
                del self._buffer[:at]
                return raw
            if at >= len(self._buffer):
                return None
            byte = self._buffer[at]
            if self.escaped and byte == START:  # a frame cut short: start again from here
                del self._buffer[:at]
                self.bad_frames += 1
                return self._next_frame()
            if self.escaped and byte == ESCAPE:
                if at + 1 >= len(self._buffer):
                    return None
                byte = self._buffer[at + 1] ^ 0x20
                at += 1
            raw.append(byte)
            at += 1
