"""The XBee radio: the stack's Radio interface over a coordinator module on a serial port.

digi-xbee (on pyserial) does the API frames, escaped or not as the module's
AP register says. A sender thread owns the port: each round it sends every
robot its newest wheel command, one unicast after another ``frame_spacing_s``
apart, and waits for each frame's transmit status, so the control loop never
blocks on the radio. Battery requests and pings jump the queue; ``stop_all``
drops whatever is waiting and sends every robot a STOP first. Per robot it
counts frames sent, delivered and failed, and the retries the module
reported; a robot whose frames failed ``unreachable_after`` times in a row is
reported unreachable. Replies from robots arrive on digi-xbee's callback
threads and are handed to the control loop through a queue.
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from collections import Counter, deque
from collections.abc import Collection, Sequence
from dataclasses import dataclass

from digi.xbee.devices import RemoteXBeeDevice
from digi.xbee.exception import TimeoutException, TransmitException, XBeeException
from digi.xbee.models.address import XBee64BitAddress
from digi.xbee.models.mode import OperatingMode
from serial import SerialException

from hardware.clock import RealClock
from hardware.coordinator_device import CoordinatorDevice
from hardware.protocol import BatteryReply, BatteryRequest, Message, Ping, Pong, ProtocolError, Stop, Wheels
from hardware.protocol import decode as decode_payload
from hardware.protocol import encode as encode_payload
from hardware.serial_sync import PortGone, SyncingSerialPort
from hardware.settings import XBeeSettings
from stack.config.schema import RadioConfig
from stack.messages import BatteryReading, Delivery, DeliveryStatus, RadioReport, WheelCommand
from stack.runtime.rate_limit import RateLimitedLog, RateLimitFilter
from stack.runtime.stopping import StopOutcome, stop_and_confirm

log = logging.getLogger(__name__)


def _tolerate_empty_payloads() -> None:
    """digi-xbee 1.5 formats every received payload for a debug line, even with debug logging
    off, and its formatter fails on the None it makes of an empty payload: its reader thread
    then stops and the device closes, for every robot. An empty payload is formatted as
    empty instead; the payload itself reaches :meth:`XBeeRadio._received` and is counted
    there as a bad one."""
    from digi.xbee.util import utils

    original = utils.hex_to_string
    if getattr(original, "tolerates_none", False):
        return

    def hex_to_string(data: bytes | None, pretty: bool = True) -> str:
        return original(b"" if data is None else data, pretty)

    hex_to_string.tolerates_none = True  # type: ignore[attr-defined]
    utils.hex_to_string = hex_to_string


class RadioError(RuntimeError):
    """The coordinator cannot be opened or used; the message says which port and why."""


@dataclass
class LinkStats:
    sent: int = 0
    delivered: int = 0
    failed: int = 0
    retries: int = 0
    failed_in_a_row: int = 0
    last_status: str = ""
    last_pong_s: float | None = None
    """When the robot last answered a ping (monotonic clock)."""

    @property
    def success_rate(self) -> float:
        return self.delivered / self.sent if self.sent else 0.0


@dataclass(frozen=True, slots=True)
class SentWheels:
    """A wheel frame (wheel speeds or a stop) as it went to the coordinator: when the robot
    was given the speeds, not when the stack wished for them (a wish can wait for the round
    of frames before it, or be replaced by a newer one before its turn)."""

    t_s: float
    """When the frame was handed to the coordinator [s, host monotonic clock]."""
    robot_id: int
    seq: int
    left_rpm: float
    right_rpm: float
    delivered: bool
    """The robot's module acknowledged it."""


SENT_WHEELS_KEPT = 500_000
"""Wheel frames :attr:`XBeeRadio.sent_wheels` keeps, the newest (hours of four robots at
their radio's pace)."""


class XBeeRadio:
    """Implements :class:`stack.runtime.backend.Radio` on the real (or emulated) coordinator."""

    def __init__(
        self, port: str, config: RadioConfig, xbee: XBeeSettings, *, status_timeout_s: float | None = None
    ) -> None:
        """``config``: the link's pacing (``[radio]``); ``xbee``: the coordinator's and the robots'
        modules (``[backend.hardware.xbee]``); ``status_timeout_s``: instead of ``xbee``'s."""
        self.port = port
        self.config = config
        if not xbee.addresses:
            raise RadioError(
                "backend.hardware.xbee.addresses is empty: the config must give each robot's 64-bit address"
            )
        _tolerate_empty_payloads()
        self._lost: str | None = None
        self._faults: Counter[str] = Counter()
        # digi-xbee's reader says on its logger what it dropped, and logs every failed read
        # of a dead port: thousands of lines a second
        self._reader_filter = RateLimitFilter(on_record=self._reader_said)
        logging.getLogger("digi.xbee.reader").addFilter(self._reader_filter)
        self.line = SyncingSerialPort(xbee.baud, port)
        self.device = CoordinatorDevice(comm_iface=self.line)
        try:
            self.device.open()
        except (SerialException, XBeeException, OSError) as exc:
            self._release_reader_log()
            raise RadioError(f"coordinator on {port}: cannot open it ({exc})") from None
        self.device.set_sync_ops_timeout(status_timeout_s or xbee.status_timeout_s)
        found = "escaped" if self.device.operating_mode == OperatingMode.ESCAPED_API_MODE else "api"
        if found != xbee.api_mode:
            self.device.close()
            self._release_reader_log()
            raise RadioError(
                f"coordinator on {port}: it runs API mode {found!r} (AP), the config says "
                f"backend.hardware.xbee.api_mode = {xbee.api_mode!r}"
            )
        self.remotes = {
            int(rid): RemoteXBeeDevice(self.device, XBee64BitAddress.from_hex_string(address))
            for rid, address in xbee.addresses.items()
        }
        self._by_address = {str(r.get_64bit_addr()): rid for rid, r in self.remotes.items()}
        self.stats = {rid: LinkStats() for rid in self.remotes}
        self.bad_payloads = 0
        self.sent_wheels: deque[SentWheels] = deque(maxlen=SENT_WHEELS_KEPT)
        """Every wheel frame sent, in order (a run's replay feeds the twin these)."""
        self.stops: dict[int, StopOutcome] = {}
        """How each robot's stop went when the radio closed."""
        self._log = RateLimitedLog(log)
        self._seq = 0
        self._lock = threading.Lock()
        self._wheels: dict[int, tuple[int, WheelCommand]] = {}
        self._urgent: list[tuple[int, Message]] = []
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._report: queue.SimpleQueue = queue.SimpleQueue()
        self.device.add_data_received_callback(self._received)
        self._thread = threading.Thread(target=self._send_loop, name="xbee-sender", daemon=True)
        self._thread.start()

    # ---------------------------------------------------------- Radio API
    def _next_seq(self) -> int:
        self._seq = (self._seq + 1) & 0xFFFF
        return self._seq

    def _check(self, robot_id: int) -> None:
        if robot_id not in self.remotes:
            raise KeyError(f"no robot with id {robot_id} in backend.hardware.xbee.addresses")

    def send_wheels(self, commands: Sequence[WheelCommand]) -> list[int]:
        seqs = []
        with self._lock:
            for command in commands:
                self._check(command.robot_id)
                seq = self._next_seq()
                self._wheels[command.robot_id] = (seq, command)  # the newest wish replaces a waiting one
                seqs.append(seq)
        self._wake.set()
        return seqs

    def request_battery(self, robot_id: int) -> None:
        self._check(robot_id)
        with self._lock:
            self._urgent.append((robot_id, BatteryRequest(self._next_seq())))
        self._wake.set()

    def ping(self, robot_id: int) -> None:
        self._check(robot_id)
        with self._lock:
            self._urgent.append((robot_id, Ping(self._next_seq())))
        self._wake.set()

    def stop_all(self, robot_ids: Collection[int] | None = None) -> dict[int, int]:
        ids = list(self.remotes) if robot_ids is None else list(robot_ids)
        for rid in ids:
            self._check(rid)
        with self._lock:
            for rid in ids:
                self._wheels.pop(rid, None)
            stops = [(rid, Stop(self._next_seq())) for rid in ids]
            self._urgent = stops + [u for u in self._urgent if not (u[0] in ids and isinstance(u[1], Wheels))]
        self._wake.set()
        return {rid: stop.seq for rid, stop in stops}

    def poll(self) -> RadioReport:
        report = RadioReport()
        while True:
            try:
                item = self._report.get_nowait()
            except queue.Empty:
                return report
            (report.statuses if isinstance(item, DeliveryStatus) else report.batteries).append(item)

    def rssi_dbm(self) -> float | None:
        """Signal strength of the last frame the coordinator received (its DB register), if it says."""
        try:
            value = self.device.get_parameter("DB")
        except (XBeeException, TimeoutException):
            return None
        return -float(value[0]) if value else None

    @property
    def bad_frames(self) -> int:
        """Frames from the coordinator that were dropped: a false start, a bad checksum, a
        frame digi-xbee could not parse."""
        return sum(n for cause, n in self.faults.items() if cause.startswith("bad frame"))

    @property
    def faults(self) -> Counter[str]:
        """What went wrong on the link, per cause: "bad frame: length" (a false start),
        "bad frame: checksum", "bad frame: parse" (digi-xbee could not make a packet of it),
        "bad payload: <cause>" (see :class:`~hardware.protocol.ProtocolError`), "port error"."""
        line = Counter({f"bad frame: {cause}": n for cause, n in self.line.dropped.items()})
        return self._faults + line

    def delivery_rates(self) -> dict[int, float]:
        return {rid: s.success_rate if s.sent else 1.0 for rid, s in self.stats.items()}

    def lost(self) -> str | None:
        """The coordinator is gone: a send failed on the port itself, or its reader stopped."""
        if self._lost is None and not self._stop.is_set() and not self.device.is_open():
            self._lost = f"coordinator on {self.port} lost: the port closed"
        return self._lost

    def _release_reader_log(self) -> None:
        logging.getLogger("digi.xbee.reader").removeFilter(self._reader_filter)

    def _reader_said(self, record: logging.LogRecord) -> bool:
        """Count what digi-xbee's reader logs; a port gone ends the reader, and is said here in
        one line instead of its traceback."""
        if record.exc_info and isinstance(record.exc_info[1], PortGone):
            if self._lost is None:
                self._lost = f"coordinator on {self.port} lost: {record.exc_info[1]}"
            log.error("%s; the reader stopped", self._lost)
            return False
        said = str(record.msg)
        if "Error processing packet" in said:
            self._faults["bad frame: parse"] += 1
        elif "Serial exception while reading" in said:
            self._faults["port error"] += 1
            if self._lost is None:
                self._lost = f"coordinator on {self.port} lost: {record.getMessage()}"
        return True

    def unreachable(self) -> set[int]:
        return {rid for rid, s in self.stats.items() if s.failed_in_a_row >= self.config.unreachable_after}

    # ------------------------------------------------------------ sending
    def _take(self) -> list[tuple[int, Message]]:
        with self._lock:
            batch = list(self._urgent)
            self._urgent.clear()
            for rid in sorted(self._wheels):
                seq, command = self._wheels[rid]
                batch.append((rid, Wheels(seq, command.left_rpm, command.right_rpm)))
            self._wheels.clear()
        return batch

    def _send_loop(self) -> None:
        spacing = self.config.frame_spacing_s
        while not self._stop.is_set():
            self._wake.wait(0.1)
            self._wake.clear()
            for robot_id, message in self._take():
                if self._stop.is_set():
                    return
                started = time.monotonic()
                self._send_one(robot_id, message)
                rest = spacing - (time.monotonic() - started)
                if rest > 0:
                    time.sleep(rest)

    def _send_one(self, robot_id: int, message: Message) -> None:
        stats = self.stats[robot_id]
        stats.sent += 1
        delivered = False
        sent_s = time.monotonic()
        if self._lost is not None:  # a dead port fails every write: the frame is lost unsent
            stats.last_status = "coordinator lost"
        else:
            delivered = self._transmit(robot_id, message, stats)
        if isinstance(message, Wheels | Stop):
            left, right = (message.left_rpm, message.right_rpm) if isinstance(message, Wheels) else (0.0, 0.0)
            self.sent_wheels.append(SentWheels(sent_s, robot_id, message.seq, left, right, delivered))
        if delivered:
            stats.delivered += 1
            stats.failed_in_a_row = 0
        else:
            stats.failed += 1
            stats.failed_in_a_row += 1
        self._report.put(
            DeliveryStatus(
                robot_id=robot_id,
                seq=message.seq,
                status=Delivery.SUCCESS if delivered else Delivery.LOST,
                t_s=time.monotonic(),
            )
        )

    def _transmit(self, robot_id: int, message: Message, stats: LinkStats) -> bool:
        """One frame to the coordinator; True if the robot's module acknowledged it."""
        try:
            status = self.device.send_data(self.remotes[robot_id], encode_payload(message))
        except TransmitException as exc:
            stats.last_status = str(exc)
            return False
        except TimeoutException:
            stats.last_status = "no transmit status"
            return False
        except (XBeeException, SerialException, OSError, TypeError) as exc:
            # (pyserial raises TypeError writing to a port closed under it: the reader closes
            # the port when it finds the device gone)
            stats.last_status = f"port error: {exc}"
            self._faults["port error"] += 1
            if self._lost is None:
                self._lost = f"coordinator on {self.port} lost: {exc}"
            self._log.error("port", "coordinator on %s: %s", self.port, exc)
            return False
        stats.retries += int(getattr(status, "transmit_retry_count", 0) or 0)
        stats.last_status = str(status.transmit_status)
        return True

    # ---------------------------------------------------------- receiving
    def _received(self, xbee_message) -> None:
        """digi-xbee's callback thread: decode and queue, nothing more."""
        robot_id = self._by_address.get(str(xbee_message.remote_device.get_64bit_addr()))
        try:
            # digi-xbee hands over None for an empty payload; bytes(None) raising here closed
            # the whole device (its reader stops on a callback's exception)
            message = decode_payload(bytes(xbee_message.data or b""))
        except ProtocolError as exc:
            self.bad_payloads += 1
            self._faults[f"bad payload: {exc.cause}"] += 1
            self._log.warning("payload", "radio: a bad payload from robot %s: %s", robot_id, exc)
            return
        if robot_id is None:
            return
        if isinstance(message, BatteryReply):
            self._report.put(BatteryReading(robot_id=robot_id, volts=message.volts, t_s=time.monotonic()))
        elif isinstance(message, Pong):
            self.stats[robot_id].last_pong_s = time.monotonic()

    def close(self) -> None:
        """Send every robot a stop and wait (boundedly) until each is confirmed, resending
        lost ones; then close the port. :attr:`stops` says how each robot's stop went."""
        if self._thread.is_alive():
            per_robot = self.config.frame_spacing_s + self.device.get_sync_ops_timeout()
            self.stops = stop_and_confirm(self, RealClock(), 0.5 + len(self.remotes) * per_robot)
        self._stop.set()
        self._wake.set()
        self._thread.join(timeout=2.0)
        if self.device.is_open():
            self.device.close()
        self._release_reader_log()
