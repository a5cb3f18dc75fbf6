"""The robot payload protocol: what travels inside each radio frame's data field.

Every payload starts with a version byte and a message type byte; see
``docs/protocol.md`` for the layout, the byte order and the firmware's rules.
Encoding refuses values that do not fit; decoding refuses a payload that is
too short, too long, of an unknown version or type, or out of range, with a
:class:`ProtocolError` that says which.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from enum import IntEnum

VERSION = 1
MAX_RPM = 327.67
"""Wheel speeds travel as signed centi-RPM in 16 bits."""


class MessageType(IntEnum):
    WHEELS = 0x01
    """host -> robot: left and right wheel speed setpoints."""
    STOP = 0x02
    """host -> robot: stop both wheels now."""
    BATTERY_REQUEST = 0x03
    """host -> robot: report the battery voltage."""
    BATTERY_REPLY = 0x83
    """robot -> host: the battery voltage."""
    PING = 0x04
    """host -> robot: are you there."""
    PONG = 0x84
    """robot -> host: yes, with the sequence number of the ping."""


class ProtocolError(ValueError):
    """A payload that cannot be encoded or decoded; the message says what was wrong, ``cause``
    which kind of wrong (for counting: "short", "version", "type", "length", "range")."""

    def __init__(self, message: str, cause: str = "range") -> None:
        super().__init__(message)
        self.cause = cause


@dataclass(frozen=True, slots=True)
class Wheels:
    seq: int
    left_rpm: float
    right_rpm: float


@dataclass(frozen=True, slots=True)
class Stop:
    seq: int


@dataclass(frozen=True, slots=True)
class BatteryRequest:
    seq: int


@dataclass(frozen=True, slots=True)
class BatteryReply:
    seq: int
    volts: float


@dataclass(frozen=True, slots=True)
class Ping:
    seq: int


@dataclass(frozen=True, slots=True)
class Pong:
    seq: int


Message = Wheels | Stop | BatteryRequest | BatteryReply | Ping | Pong

_HEADER = struct.Struct("<BBH")  # version, type, sequence number
_BODY = {
    MessageType.WHEELS: struct.Struct("<hh"),  # left, right [centi-RPM]
    MessageType.STOP: struct.Struct("<"),
    MessageType.BATTERY_REQUEST: struct.Struct("<"),
    MessageType.BATTERY_REPLY: struct.Struct("<H"),  # [mV]
    MessageType.PING: struct.Struct("<"),
    MessageType.PONG: struct.Struct("<"),
}
_TYPE_OF = {
    Wheels: MessageType.WHEELS,
    Stop: MessageType.STOP,
    BatteryRequest: MessageType.BATTERY_REQUEST,
    BatteryReply: MessageType.BATTERY_REPLY,
    Ping: MessageType.PING,
    Pong: MessageType.PONG,
}


def encode(message: Message) -> bytes:
    kind = _TYPE_OF.get(type(message))
    if kind is None:
        raise ProtocolError(f"cannot encode {message!r}: not a protocol message")
    if not 0 <= message.seq <= 0xFFFF:
        raise ProtocolError(f"sequence number {message.seq} does not fit 16 bits")
    header = _HEADER.pack(VERSION, kind, message.seq)
    if isinstance(message, Wheels):
        for name in ("left_rpm", "right_rpm"):
            value = getattr(message, name)
            if not abs(value) <= MAX_RPM:
                raise ProtocolError(f"{name} = {value} is beyond the protocol's +-{MAX_RPM} RPM")
        return header + _BODY[kind].pack(round(message.left_rpm * 100), round(message.right_rpm * 100))
    if isinstance(message, BatteryReply):
        if not 0 <= message.volts <= 65.535:
            raise ProtocolError(f"battery voltage {message.volts} V does not fit the protocol")
        return header + _BODY[kind].pack(round(message.volts * 1000))
    return header


def decode(payload: bytes) -> Message:
    data = bytes(payload)
    if len(data) < _HEADER.size:
        raise ProtocolError(
            f"payload of {len(data)} bytes is shorter than the {_HEADER.size}-byte header", "short"
        )
    version, kind_byte, seq = _HEADER.unpack_from(data)
    if version != VERSION:
        raise ProtocolError(f"protocol version {version}, this host speaks version {VERSION}", "version")
    try:
        kind = MessageType(kind_byte)
    except ValueError:
        raise ProtocolError(f"unknown message type 0x{kind_byte:02x}", "type") from None
    body = _BODY[kind]
    expected = _HEADER.size + body.size
    if len(data) != expected:
        raise ProtocolError(f"{kind.name} payload of {len(data)} bytes, expected {expected}", "length")
    values = body.unpack_from(data, _HEADER.size)
    if kind == MessageType.WHEELS:
        return Wheels(seq, values[0] / 100, values[1] / 100)
    if kind == MessageType.BATTERY_REPLY:
        return BatteryReply(seq, values[0] / 1000)
    empty: dict[MessageType, type[Stop | BatteryRequest | Ping | Pong]] = {
        MessageType.STOP: Stop,
        MessageType.BATTERY_REQUEST: BatteryRequest,
        MessageType.PING: Ping,
        MessageType.PONG: Pong,
    }
    return empty[kind](seq)
