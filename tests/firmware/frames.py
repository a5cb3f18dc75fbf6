"""XBee frames as the robot's module puts them on its serial line, built with digi-xbee."""

from __future__ import annotations

from digi.xbee.models.address import XBee16BitAddress, XBee64BitAddress
from digi.xbee.models.mode import OperatingMode
from digi.xbee.packets.common import ReceivePacket, TransmitPacket

from hardware.protocol import Message, encode

COORDINATOR = XBee64BitAddress.from_hex_string("0000000000000000")


def receive_frame(payload: bytes, *, escaped: bool) -> bytes:
    """A 0x90 Receive Packet from the coordinator carrying ``payload``."""
    mode = OperatingMode.ESCAPED_API_MODE if escaped else OperatingMode.API_MODE
    packet = ReceivePacket(
        COORDINATOR, XBee16BitAddress.COORDINATOR_ADDRESS, 0x01, rf_data=bytearray(payload), op_mode=mode
    )
    return bytes(packet.output(escaped=escaped))


def command(message: Message, *, escaped: bool) -> bytes:
    return receive_frame(encode(message), escaped=escaped)


def transmit_frame(payload: bytes, *, escaped: bool) -> bytes:
    """What the firmware must send: a 0x10 to the coordinator, frame id 0 (no status)."""
    packet = TransmitPacket(
        0, COORDINATOR, XBee16BitAddress.UNKNOWN_ADDRESS, 0, 0, rf_data=bytearray(payload)
    )
    return bytes(packet.output(escaped=escaped))
