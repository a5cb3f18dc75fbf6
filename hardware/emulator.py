"""A stand-in for the coordinator XBee module, on a pseudo-terminal.

It speaks what the real module speaks on its serial side, in API mode
(escaped or not): it answers the AT commands (0x08/0x09) that digi-xbee asks
when it opens the port, answers each Transmit Request (0x10) with a Transmit
Status (0x8B), hands each request's payload to a robot (a callback: the twin,
or a test), and sends what a robot answers back as a Receive Packet (0x90).
Frames are built and parsed with digi-xbee's own packet classes; only the
byte stream is cut into frames here (start byte, length, checksum).
Loss of frames, loss of transmit statuses and delay are configurable, and
garbage can be put on the line.
"""

from __future__ import annotations

import logging
import os
import random
import threading
import time
import tty
from collections.abc import Callable, Mapping
from pathlib import Path

from digi.xbee.exception import InvalidPacketException
from digi.xbee.models.address import XBee16BitAddress, XBee64BitAddress
from digi.xbee.models.mode import OperatingMode
from digi.xbee.models.status import ATCommandStatus, TransmitStatus
from digi.xbee.packets.aft import ApiFrameType
from digi.xbee.packets.base import XBeeAPIPacket
from digi.xbee.packets.common import (
    ATCommResponsePacket,
    ReceivePacket,
    RemoteATCommandResponsePacket,
    TransmitStatusPacket,
)
from digi.xbee.packets.factory import build_frame

log = logging.getLogger(__name__)

START = 0x7E
ESCAPE = 0x7D
ESCAPED = {0x7E, 0x7D, 0x11, 0x13}
READ_CHUNK = 4096
"""Bytes the emulator reads off the line at most at once."""

RobotHandler = Callable[[str, bytes], bytes | None]
"""(64-bit address as 16 hex digits, payload) -> reply payload or None."""


def check_link(link: Path) -> None:
    """Refuse a link path that holds anything but a stale emulator link: a file, a folder, or a
    link to a device that is there (another emulator's, or a real port)."""
    if link.is_symlink():
        target = Path(os.readlink(link))
        if target.exists():
            raise ValueError(f"--link {link}: a link to {target}, which is in use (another emulator?)")
    elif link.exists():
        raise ValueError(f"--link {link}: exists and is not a link an emulator made; choose a new path")


class CoordinatorEmulator:
    def __init__(
        self,
        link: Path,
        handler: RobotHandler,
        *,
        escaped: bool = False,
        serial_high: int = 0x0013A200,
        serial_low: int = 0x40000001,
        pan_id: int = 0x1234,
        loss_prob: float = 0.0,
        status_loss_prob: float = 0.0,
        delay_s: float = 0.002,
        seed: int = 0,
        routers: Mapping[str, Mapping[str, bytes]] | None = None,
    ) -> None:
        self.link = Path(link)
        self.handler = handler
        self.mode = OperatingMode.ESCAPED_API_MODE if escaped else OperatingMode.API_MODE
        self.loss_prob = loss_prob
        self.status_loss_prob = status_loss_prob
        """Probability that a frame is delivered but its transmit status never comes back."""
        self.delay_s = delay_s
        self._rng = random.Random(seed)
        self.registers = {
            "AP": bytes([2 if escaped else 1]),
            "HV": bytes([0x22, 0x00]),
            "VR": bytes([0x40, 0x60]),
            "SH": serial_high.to_bytes(4, "big"),
            "SL": serial_low.to_bytes(4, "big"),
            "NI": b"COORDINATOR",
            "MY": bytes([0x00, 0x00]),
            "CE": bytes([0x01]),
            "ID": pan_id.to_bytes(8, "big"),
            "OP": pan_id.to_bytes(8, "big"),
            "AI": bytes([0x00]),
            "SM": bytes([0x00]),
            "DB": bytes([0x2E]),
            "N?": (1000).to_bytes(4, "big"),
        }
        self.routers = {address.upper(): dict(registers) for address, registers in (routers or {}).items()}
        """The robots' modules in the network, by 64-bit address: their registers, which node
        discovery (ND) reports and remote AT commands (0x17) read and set."""
        self.transmits = 0
        self.lost = 0
        self.bad_frames = 0
        check_link(self.link)
        self._pending = bytearray()
        """Bytes read off the line, not yet taken by a frame."""
        self._master, slave = os.openpty()
        tty.setraw(slave)
        self._slave_name = os.ttyname(slave)
        self._slave = slave
        if self.link.is_symlink():  # a stale link of an emulator gone
            self.link.unlink()
        self.link.symlink_to(self._slave_name)
        self._write_lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._serve, name="xbee-emulator", daemon=True)
        self._thread.start()

    # ----------------------------------------------------------- the line
    def _read_exact(self, n: int) -> bytes | None:
        """``n`` bytes off the line, read in as many as have come at once: a read a byte took
        the interpreter's lock back once a byte, and on a busy host (a camera rendered beside
        it) each wait for it made a frame reach its robot 20 ms late, by 20 ms more or less."""
        pending = self._pending
        while len(pending) < n:
            if self._stop.is_set():
                return None
            try:
                chunk = os.read(self._master, READ_CHUNK)
            except OSError:
                return None
            if not chunk:
                return None
            pending += chunk
        out = bytes(pending[:n])
        del pending[:n]
        return out

    def _read_byte(self) -> int | None:
        """One byte of the frame body, unescaped in escaped API mode."""
        b = self._read_exact(1)
        if b is None:
            return None
        if self.mode == OperatingMode.ESCAPED_API_MODE and b[0] == ESCAPE:
            nxt = self._read_exact(1)
            return None if nxt is None else nxt[0] ^ 0x20
        return b[0]

    def _next_frame(self) -> bytearray | None:
        while True:
            b = self._read_exact(1)
            if b is None:
                return None
            if b[0] == START:
                break
        high, low = self._read_byte(), self._read_byte()
        if high is None or low is None:
            return None
        length = (high << 8) | low
        body = []
        for _ in range(length + 1):
            value = self._read_byte()
            if value is None:
                return None
            body.append(value)
        return bytearray([START, high, low, *body])

    def _send(self, packet: XBeeAPIPacket) -> None:
        data = packet.output(escaped=self.mode == OperatingMode.ESCAPED_API_MODE)
        with self._write_lock:
            try:
                os.write(self._master, bytes(data))
            except OSError:
                if self._stop.is_set():
                    return  # the line was closed under this thread: the module is unplugged
                raise

    def inject(self, raw: bytes) -> None:
        """Put raw bytes on the host's side of the line (garbage, broken frames)."""
        with self._write_lock:
            os.write(self._master, raw)

    # ------------------------------------------------------------ serving
    def _serve(self) -> None:
        while not self._stop.is_set():
            frame = self._next_frame()
            if frame is None:
                return
            try:
                packet = build_frame(frame, OperatingMode.API_MODE)
            except InvalidPacketException as exc:
                self.bad_frames += 1
                log.warning("emulator: dropped a bad frame from the host: %s", exc)
                continue
            kind = packet.get_frame_type()
            if kind in (ApiFrameType.AT_COMMAND, ApiFrameType.AT_COMMAND_QUEUE):
                self._answer_at(packet)
            elif kind == ApiFrameType.TRANSMIT_REQUEST:
                self._transmit(packet)
            elif kind == ApiFrameType.REMOTE_AT_COMMAND_REQUEST:
                self._answer_remote_at(packet)

    def _answer_at(self, packet) -> None:
        command = packet.command if isinstance(packet.command, str) else packet.command.decode()
        if command == "ND":
            self._discover(packet.frame_id)
            return
        if packet.parameter:
            self.registers[command] = bytes(packet.parameter)
            value = None
        else:
            value = self.registers.get(command)
        self._send(ATCommResponsePacket(packet.frame_id, command, comm_value=value, op_mode=self.mode))

    def _discover(self, frame_id: int) -> None:
        """Node discovery: a response for each router in the network (16-bit and 64-bit
        address, node id, parent, role: router), then the empty one that ends it."""
        for registers in self.routers.values():
            info = (
                registers["MY"]
                + registers["SH"]
                + registers["SL"]
                + registers["NI"]
                + b"\x00"
                + b"\xff\xfe"  # parent: none
                + b"\x01"  # device type: router
                + b"\x00"  # status
                + b"\xc1\x05"  # profile
                + b"\x10\x1e"  # manufacturer
            )
            self._send(ATCommResponsePacket(frame_id, "ND", comm_value=bytearray(info), op_mode=self.mode))
        self._send(ATCommResponsePacket(frame_id, "ND", op_mode=self.mode))

    def _answer_remote_at(self, packet) -> None:
        command = packet.command if isinstance(packet.command, str) else packet.command.decode()
        address = str(packet.x64bit_dest_addr).upper()
        registers = self.routers.get(address)
        x16 = XBee16BitAddress(registers["MY"]) if registers else XBee16BitAddress.UNKNOWN_ADDRESS
        if registers is None:
            status, value = ATCommandStatus.TX_FAILURE, None
        elif packet.parameter:
            registers[command] = bytes(packet.parameter)
            status, value = ATCommandStatus.OK, None
        else:
            status, value = ATCommandStatus.OK, registers.get(command)
        self._send(
            RemoteATCommandResponsePacket(
                packet.frame_id,
                packet.x64bit_dest_addr,
                x16,
                command,
                status,
                comm_value=bytearray(value) if value else None,
                op_mode=self.mode,
            )
        )

    def _transmit(self, packet) -> None:
        self.transmits += 1
        address = str(packet.x64bit_dest_addr)
        payload = bytes(packet.rf_data or b"")
        lost = self._rng.random() < self.loss_prob
        if self.delay_s:
            time.sleep(self.delay_s)
        if lost:
            self.lost += 1
            status = TransmitStatus.NETWORK_ACK_FAILURE
        else:
            status = TransmitStatus.SUCCESS
        if packet.frame_id and self._rng.random() >= self.status_loss_prob:
            self._send(
                TransmitStatusPacket(
                    packet.frame_id,
                    XBee16BitAddress.from_hex_string("0001"),
                    0 if not lost else 3,
                    transmit_status=status,
                    op_mode=self.mode,
                )
            )
        if lost:
            return
        reply = self.handler(address, payload)
        if reply is not None:
            self._send(
                ReceivePacket(
                    XBee64BitAddress.from_hex_string(address),
                    XBee16BitAddress.from_hex_string("0001"),
                    0x01,
                    rf_data=bytearray(reply),
                    op_mode=self.mode,
                )
            )

    def close(self) -> None:
        self._stop.set()
        for fd in (self._master, self._slave):
            try:
                os.close(fd)
            except OSError:
                pass
        if self.link.is_symlink() and os.readlink(self.link) == self._slave_name:
            self.link.unlink()  # only the link this emulator made
        self._thread.join(timeout=2.0)
