"""The reference robot's firmware in the loop: ``robot.elf`` on simavr inside the board model
(``firmware/sim/board.c``), as a process paced by simulated time.

The board model wires the MCU's USART1 to this process's pipes, drives a DC motor model from
the DRV8835's pins and feeds its encoder edges and the battery's voltage back to the chip.
:class:`FirmwareBoard` starts it with the robot's constants from the config, hands it the
bytes the robot's XBee puts on the line, runs it for a span of simulated time and reads
what the firmware sent and where the wheels are. ``make firmware`` builds both programs.
"""

from __future__ import annotations

import struct
import subprocess
from dataclasses import dataclass
from pathlib import Path

from hardware.settings import hardware_settings
from stack.config.schema import ArenaConfig

FIRMWARE_BUILD = Path(__file__).resolve().parents[1] / "firmware" / "build"
DEFAULT_ELF = FIRMWARE_BUILD / "robot.elf"
DEFAULT_BOARD = FIRMWARE_BUILD / "board"
MOTOR_TIME_CONSTANT_S = 0.03
"""The board model's gearmotor: mechanical time constant of a micro metal gearmotor [s]."""

STARTUP_S = 0.01
"""Run before the first byte: the chip out of reset, its UART on (bytes sent to a UART not
yet enabled are lost, as on the board)."""

_HEAD = struct.Struct("<cH")
_STATE = struct.Struct("<dQdddddd")


class BoardError(RuntimeError):
    """The board model could not start or stopped; the message says why."""


@dataclass(frozen=True, slots=True)
class WheelState:
    rpm: float
    turns: float
    """The wheel's angle since the start [turns]."""
    duty: float
    """The DRV8835's drive, -1..1 (negative: PHASE high, backwards)."""


@dataclass(frozen=True, slots=True)
class BoardState:
    time_s: float
    """Simulated time since the chip's reset [s]."""
    cycles: int
    left: WheelState
    right: WheelState


class FirmwareBoard:
    """One robot: its firmware on a simulated ATmega32U4 and the board around it."""

    def __init__(
        self,
        config: ArenaConfig,
        *,
        elf: Path = DEFAULT_ELF,
        board: Path | None = None,
        motor_time_constant_s: float = MOTOR_TIME_CONSTANT_S,
        battery_v: float | None = None,
    ) -> None:
        board = Path(elf).with_name("board") if board is None else board  # built beside it
        for path, what in ((elf, "the firmware"), (board, "the board model")):
            if not Path(path).is_file():
                raise BoardError(f"{what} {path} is not built: run make firmware")
        fw = hardware_settings(config).firmware
        command = [
            str(board),
            str(elf),
            repr(fw.encoder_counts_per_motor_rev * fw.gear_ratio),
            repr(fw.motor_rated_rpm),
            repr(fw.motor_rated_v),
            repr(motor_time_constant_s),
            repr(fw.battery_divider),
            repr(fw.adc_reference_v),
        ]
        self._process = subprocess.Popen(
            command, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE
        )
        self._received = bytearray()
        self.state = BoardState(0.0, 0, WheelState(0.0, 0.0, 0.0), WheelState(0.0, 0.0, 0.0))
        self.set_battery(config.robot.battery.full_v if battery_v is None else battery_v)
        self.run(STARTUP_S)

    def _send(self, kind: bytes, body: bytes) -> None:
        stdin = self._process.stdin
        assert stdin is not None
        try:
            stdin.write(_HEAD.pack(kind, len(body)) + body)
            stdin.flush()
        except BrokenPipeError:
            raise BoardError(self._death()) from None

    def _death(self) -> str:
        self._process.wait(timeout=5)
        stderr = self._process.stderr.read().decode(errors="replace").strip() if self._process.stderr else ""
        return f"the board model stopped (exit {self._process.returncode}): {stderr or 'no message'}"

    def send(self, data: bytes) -> None:
        """Bytes from the robot's XBee to the MCU's USART1 (they arrive at its baud)."""
        for at in range(0, len(data), 0xFFFF):
            self._send(b"U", data[at : at + 0xFFFF])

    def set_battery(self, volts: float) -> None:
        self._send(b"B", struct.pack("<d", volts))

    def run(self, seconds: float) -> BoardState:
        """Run the board for ``seconds`` of simulated time; what the firmware sent meanwhile
        waits in :meth:`take_sent`."""
        self.start_run(seconds)
        return self.finish_run()

    def start_run(self, seconds: float) -> None:
        """Let the board run ``seconds`` on its own (several boards run at once so, each in
        its process); :meth:`finish_run` waits for it."""
        if seconds < 0:
            raise ValueError(f"cannot run the board for {seconds} s")
        self._send(b"R", struct.pack("<d", seconds))

    def finish_run(self) -> BoardState:
        stdout = self._process.stdout
        assert stdout is not None
        while True:
            head = stdout.read(_HEAD.size)
            if len(head) < _HEAD.size:
                raise BoardError(self._death())
            kind, length = _HEAD.unpack(head)
            body = stdout.read(length)
            if kind == b"U":
                self._received += body
                continue
            t, cycles, *wheels = _STATE.unpack(body)
            self.state = BoardState(t, cycles, WheelState(*wheels[:3]), WheelState(*wheels[3:]))
            return self.state

    def take_sent(self) -> bytes:
        """The bytes the firmware sent its XBee since the last call."""
        out = bytes(self._received)
        self._received.clear()
        return out

    def close(self) -> None:
        if self._process.poll() is None:
            if self._process.stdin:
                self._process.stdin.close()
            try:
                self._process.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self._process.kill()
                self._process.wait()
        for stream in (self._process.stdout, self._process.stderr):
            if stream:
                stream.close()

    def __enter__(self) -> FirmwareBoard:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
