"""Every robot of the emulated table on its firmware: one board model per robot (simavr, see
:mod:`hardware.firmware_board`), kept in step with the wall clock by a thread.

:meth:`FirmwareFleet.handle` is the coordinator emulator's robot handler: a payload for a
robot goes onto that robot's serial line as its XBee would put it there (a 0x90 frame), and
for a request (BATTERY_REQUEST, PING) it waits for the firmware's answer, as the real module
hands it back some milliseconds later. :meth:`FirmwareFleet.wheel_rpm` is where each
board's motors turn, for the twin's wheels. The boards run in simulated time: when the
machine cannot keep up they fall behind the wall clock, and :attr:`lag_s` says how far.
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from pathlib import Path

from hardware.firmware_board import FirmwareBoard
from hardware.protocol import BatteryRequest, Ping, ProtocolError, decode
from hardware.robot_xbee import RobotLine
from hardware.settings import hardware_settings
from stack.config.schema import ArenaConfig

log = logging.getLogger(__name__)

STEP_S = 0.005
"""Simulated time each board runs at a go, at most (the twin reads the wheels this often)."""
MAX_STEP_S = 0.02
"""The longest run at a go, when the boards are behind the wall clock [s]."""
REPLY_TIMEOUT_S = 0.5
"""Longest wait for a firmware's answer to a request; the real module's is tens of ms."""


class FirmwareFleet:
    def __init__(
        self,
        config: ArenaConfig,
        robot_ids: list[int],
        *,
        elf: Path,
        board: Path | None = None,
        battery_v: dict[int, float] | None = None,
    ) -> None:
        escaped = hardware_settings(config).xbee.api_mode == "escaped"
        self._boards: dict[int, FirmwareBoard] = {}
        try:
            for rid in robot_ids:
                volts = None if battery_v is None else battery_v.get(rid)
                self._boards[rid] = FirmwareBoard(config, elf=elf, board=board, battery_v=volts)
        except BaseException:
            for started in self._boards.values():
                started.close()
            raise
        self._lines = {rid: RobotLine(escaped=escaped) for rid in robot_ids}
        self._lock = threading.Lock()
        self._outbox: dict[int, bytearray] = {rid: bytearray() for rid in robot_ids}
        self._batteries: dict[int, float] = {}
        self._replies: dict[int, queue.SimpleQueue[bytes]] = {rid: queue.SimpleQueue() for rid in robot_ids}
        self._wheels = {rid: (0.0, 0.0) for rid in robot_ids}
        self.lag_s = 0.0
        """How far the boards' simulated time is behind the wall clock, at the last step [s]."""
        self.max_lag_s = 0.0
        """The most it was behind since the start [s]."""
        self._stop = threading.Event()
        self._started = time.monotonic()
        self._sim_start = {rid: b.state.time_s for rid, b in self._boards.items()}
        self._thread = threading.Thread(target=self._run, name="firmware-fleet", daemon=True)
        self._thread.start()

    # ------------------------------------------------------------- the radio
    def handle(self, robot_id: int, payload: bytes) -> bytes | None:
        """The robot's XBee received ``payload`` from the coordinator; returns the firmware's
        answer to a request (None for a command, or when none came in time)."""
        line = self._lines[robot_id]
        with self._lock:
            self._outbox[robot_id] += line.to_robot(payload)
        try:
            request = decode(payload)
        except ProtocolError:
            return None  # the firmware drops it too
        if not isinstance(request, BatteryRequest | Ping):
            return None
        deadline = time.monotonic() + REPLY_TIMEOUT_S
        while (left := deadline - time.monotonic()) > 0:
            try:
                reply = self._replies[robot_id].get(timeout=left)
            except queue.Empty:
                break
            try:
                if decode(reply).seq == request.seq:
                    return reply
            except ProtocolError:
                log.warning("robot %d's firmware sent a payload the host cannot read", robot_id)
        log.warning("robot %d's firmware did not answer %s in %g s", robot_id, request, REPLY_TIMEOUT_S)
        return None

    def set_battery(self, robot_id: int, volts: float) -> None:
        with self._lock:
            self._batteries[robot_id] = volts

    def wheel_rpm(self) -> dict[int, tuple[float, float]]:
        """Robot id -> (left, right) speeds of its board's wheels now [RPM]."""
        with self._lock:
            return dict(self._wheels)

    # ---------------------------------------------------------- the pacing
    def _run(self) -> None:
        try:
            while not self._stop.is_set():
                target = time.monotonic() - self._started
                # behind the wall clock: longer runs, fewer round trips to the boards
                step = STEP_S if self.lag_s <= STEP_S else min(self.lag_s, MAX_STEP_S)
                for rid, board in self._boards.items():
                    with self._lock:
                        out, self._outbox[rid] = bytes(self._outbox[rid]), bytearray()
                        volts = self._batteries.pop(rid, None)
                    if volts is not None:
                        board.set_battery(volts)
                    if out:
                        board.send(out)
                    elapsed = board.state.time_s - self._sim_start[rid]
                    board.start_run(min(max(target - elapsed, 0.0), step))
                behind = 0.0
                for rid, board in self._boards.items():  # meanwhile every board ran, in its process
                    state = board.finish_run()
                    behind = max(behind, target - (state.time_s - self._sim_start[rid]))
                    for reply in self._lines[rid].from_robot(board.take_sent()):
                        self._replies[rid].put(reply)
                    with self._lock:
                        self._wheels[rid] = (state.left.rpm, state.right.rpm)
                self.lag_s = behind
                self.max_lag_s = max(self.max_lag_s, behind)
                if behind <= 0.0:
                    time.sleep(0.001)
        except Exception:
            log.exception("the firmware's boards stopped")
            with self._lock:
                self._wheels = {rid: (0.0, 0.0) for rid in self._wheels}

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5.0)
        for board in self._boards.values():
            board.close()
