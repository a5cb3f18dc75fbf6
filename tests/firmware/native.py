"""The firmware's pure C compiled for the host, and its functions typed for ctypes.

:func:`build` compiles ``firmware/src`` (with ``shim.c`` beside this file) against a header
generated from a config, with the same warnings-as-errors as the AVR build; :class:`Firmware`
wraps the shared library.
"""

from __future__ import annotations

import ctypes
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

from hardware.firmware_constants import write_header
from stack.config.schema import ArenaConfig

ROOT = Path(__file__).resolve().parents[2]
SOURCES = ROOT / "firmware" / "src"
SHIM = Path(__file__).with_name("shim.c")
FLAGS = ["-std=c11", "-O1", "-Wall", "-Wextra", "-Werror", "-Wconversion", "-shared", "-fPIC"]
PAYLOAD_STATUS = ("ok", "short", "version", "type", "length")


def host_compiler() -> str | None:
    return shutil.which("gcc")


def build(config: ArenaConfig, folder: Path) -> Path:
    """The shared library for ``config`` in ``folder``; a compiler error fails with its text."""
    write_header(config, folder / "config.h", "the tests' config")
    library = folder / "libfirmware.so"
    sources = sorted(str(p) for p in SOURCES.glob("*.c")) + [str(SHIM)]
    command = [str(host_compiler()), *FLAGS, f"-I{folder}", f"-I{SOURCES}", *sources, "-o", str(library)]
    result = subprocess.run(command, capture_output=True, text=True, check=False)
    if result.returncode:
        raise AssertionError(f"the firmware does not compile for the host:\n{result.stderr}")
    return library


class HostMessage(ctypes.Structure):
    _fields_ = [
        ("type", ctypes.c_uint8),
        ("seq", ctypes.c_uint16),
        ("left_centi_rpm", ctypes.c_int16),
        ("right_centi_rpm", ctypes.c_int16),
    ]


class CommandState(ctypes.Structure):
    _fields_ = [
        ("setpoint_centi_rpm", ctypes.c_int16 * 2),
        ("last_seq", ctypes.c_uint16),
        ("have_seq", ctypes.c_uint8),
        ("silent_ticks", ctypes.c_uint16),
        ("applied", ctypes.c_uint16),
        ("stale", ctypes.c_uint16),
        ("watchdog_stops", ctypes.c_uint16),
    ]


class WheelPid(ctypes.Structure):
    _fields_ = [
        ("reference_rpm", ctypes.c_float),
        ("integral", ctypes.c_float),
        ("last_rpm", ctypes.c_float),
        ("duty", ctypes.c_float),
    ]


class Event(ctypes.Structure):
    _fields_ = [
        ("at_byte", ctypes.c_uint32),
        ("kind", ctypes.c_uint8),
        ("seq", ctypes.c_uint16),
        ("left_centi_rpm", ctypes.c_int16),
        ("right_centi_rpm", ctypes.c_int16),
        ("tx_offset", ctypes.c_uint32),
        ("tx_length", ctypes.c_uint16),
    ]


APPLIED, ANSWERED = 1, 2
MAX_TX_FRAME = 1 + 2 * (2 + 14 + 16 + 1)


@dataclass(frozen=True)
class Applied:
    at_byte: int
    seq: int
    left_centi_rpm: int
    right_centi_rpm: int


@dataclass(frozen=True)
class Answered:
    at_byte: int
    frame: bytes


def _bytes(data: bytes) -> ctypes.Array[ctypes.c_uint8]:
    return (ctypes.c_uint8 * max(len(data), 1)).from_buffer_copy(data or b"\0")


class Firmware:
    """The host build of the firmware's pure logic."""

    def __init__(self, library: Path) -> None:
        lib = ctypes.CDLL(str(library))
        u8, u16, u32, i16, i32 = (
            ctypes.c_uint8,
            ctypes.c_uint16,
            ctypes.c_uint32,
            ctypes.c_int16,
            ctypes.c_int32,
        )
        p = ctypes.POINTER
        lib.shim_link_new.restype = ctypes.c_void_p
        lib.shim_link_new.argtypes = [u8]
        lib.shim_link_free.argtypes = [ctypes.c_void_p]
        lib.shim_link_run.restype = i32
        lib.shim_link_run.argtypes = [ctypes.c_void_p, p(u8), u32, u16, p(Event), u32, p(u8), u32]
        lib.shim_link_commands.restype = p(CommandState)
        lib.shim_link_commands.argtypes = [ctypes.c_void_p]
        lib.shim_link_dropped.restype = u16
        lib.shim_link_dropped.argtypes = [ctypes.c_void_p, u8]
        lib.shim_link_other_frames.restype = u16
        lib.shim_link_other_frames.argtypes = [ctypes.c_void_p]
        lib.shim_link_not_coordinator.restype = u16
        lib.shim_link_not_coordinator.argtypes = [ctypes.c_void_p]
        lib.shim_link_take_brake.restype = u8
        lib.shim_link_take_brake.argtypes = [ctypes.c_void_p]
        lib.shim_parse.restype = i32
        lib.shim_parse.argtypes = [u8, p(u8), u32, p(u8), u32, p(u16), u32]
        lib.shim_constant_count.restype = u32
        lib.shim_constant_name.restype = ctypes.c_char_p
        lib.shim_constant_name.argtypes = [u32]
        lib.shim_constant_value.restype = ctypes.c_double
        lib.shim_constant_value.argtypes = [u32]
        lib.xbee_encode_transmit.restype = u16
        lib.xbee_encode_transmit.argtypes = [p(u8), u8, u8, p(u8)]
        lib.payload_decode.restype = ctypes.c_int
        lib.payload_decode.argtypes = [p(u8), u8, p(HostMessage)]
        lib.payload_encode_battery_reply.restype = u8
        lib.payload_encode_battery_reply.argtypes = [u16, u16, p(u8)]
        lib.payload_encode_pong.restype = u8
        lib.payload_encode_pong.argtypes = [u16, p(u8)]
        lib.seq_is_older.restype = u8
        lib.seq_is_older.argtypes = [u16, u16]
        lib.command_state_init.argtypes = [p(CommandState)]
        lib.command_state_apply.restype = u8
        lib.command_state_apply.argtypes = [p(CommandState), p(HostMessage)]
        lib.command_state_tick.restype = u8
        lib.command_state_tick.argtypes = [p(CommandState)]
        lib.clip_centi_rpm.restype = i16
        lib.clip_centi_rpm.argtypes = [i16]
        lib.wheel_pid_init.argtypes = [p(WheelPid)]
        lib.wheel_pid_step.restype = ctypes.c_float
        lib.wheel_pid_step.argtypes = [p(WheelPid), i16, i16, u16]
        lib.wheel_rpm_from_counts.restype = ctypes.c_float
        lib.wheel_rpm_from_counts.argtypes = [i16]
        self.lib = lib

    # ----------------------------------------------------------- constants
    def constants(self) -> dict[str, float]:
        lib = self.lib
        return {
            lib.shim_constant_name(i).decode(): lib.shim_constant_value(i)
            for i in range(lib.shim_constant_count())
        }

    # -------------------------------------------------------------- frames
    def parse(self, stream: bytes, *, escaped: bool) -> list[bytes]:
        """The frames (their data: API id and body) the parser takes from ``stream``."""
        cap = len(stream) + 1
        out = (ctypes.c_uint8 * cap)()
        lengths = (ctypes.c_uint16 * cap)()
        count = self.lib.shim_parse(int(escaped), _bytes(stream), len(stream), out, cap, lengths, cap)
        assert count >= 0
        frames, at = [], 0
        for length in lengths[:count]:
            frames.append(bytes(out[at : at + length]))
            at += length
        return frames

    def encode_transmit(self, payload: bytes, *, escaped: bool) -> bytes:
        out = (ctypes.c_uint8 * MAX_TX_FRAME)()
        n = self.lib.xbee_encode_transmit(_bytes(payload), len(payload), int(escaped), out)
        return bytes(out[:n])

    # ------------------------------------------------------------- payloads
    def decode(self, payload: bytes) -> tuple[str, HostMessage]:
        message = HostMessage()
        status = self.lib.payload_decode(_bytes(payload), len(payload), ctypes.byref(message))
        return PAYLOAD_STATUS[status], message

    def battery_reply(self, seq: int, millivolts: int) -> bytes:
        out = (ctypes.c_uint8 * 16)()
        return bytes(out[: self.lib.payload_encode_battery_reply(seq, millivolts, out)])

    def pong(self, seq: int) -> bytes:
        out = (ctypes.c_uint8 * 16)()
        return bytes(out[: self.lib.payload_encode_pong(seq, out)])


class Link:
    """One robot's end of the radio (robot_link_t), fed whole streams."""

    def __init__(self, firmware: Firmware, *, escaped: bool) -> None:
        self.lib = firmware.lib
        self.handle = self.lib.shim_link_new(int(escaped))
        assert self.handle

    def close(self) -> None:
        self.lib.shim_link_free(self.handle)

    def feed(self, stream: bytes, battery_mv: int = 3900) -> list[Applied | Answered]:
        cap = len(stream) // 4 + 8
        events = (Event * cap)()
        tx_cap = cap * MAX_TX_FRAME
        tx = (ctypes.c_uint8 * tx_cap)()
        count = self.lib.shim_link_run(
            self.handle, _bytes(stream), len(stream), battery_mv, events, cap, tx, tx_cap
        )
        assert count >= 0, "the shim's buffers were too small"
        out: list[Applied | Answered] = []
        for e in events[:count]:
            if e.kind == APPLIED:
                out.append(Applied(e.at_byte, e.seq, e.left_centi_rpm, e.right_centi_rpm))
            else:
                out.append(Answered(e.at_byte, bytes(tx[e.tx_offset : e.tx_offset + e.tx_length])))
        return out

    @property
    def commands(self) -> CommandState:
        return self.lib.shim_link_commands(self.handle).contents

    def tick(self, n: int = 1) -> int:
        """n PID periods; returns how many of them fired the watchdog."""
        state = self.lib.shim_link_commands(self.handle)
        return sum(self.lib.command_state_tick(state) for _ in range(n))

    def dropped(self, status: str) -> int:
        return self.lib.shim_link_dropped(self.handle, PAYLOAD_STATUS.index(status))

    @property
    def other_frames(self) -> int:
        return self.lib.shim_link_other_frames(self.handle)

    def take_brake(self) -> bool:
        return bool(self.lib.shim_link_take_brake(self.handle))
