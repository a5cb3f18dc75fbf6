"""Flashing a robot: avrdude (Debian's) through the Fio v3's Caterina bootloader.

Caterina listens for 8 s after a reset, as a USB serial port of its own. A board that runs an
Arduino sketch resets into it when its port is opened at 1200 baud and closed (the "1200-baud
touch"); the robot's firmware has no USB stack, so on a board that runs it the reset button
does it. :func:`flash` tries the touch, waits for the bootloader's port, runs avrdude (which
verifies what it wrote), and turns avrdude's output into one sentence on what went wrong.
"""

from __future__ import annotations

import shutil
import subprocess
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import serial

BOOTLOADER_WAIT_S = 8.0
"""How long Caterina stays in the bootloader after a reset, and how long the port is awaited."""
TOUCH_BAUD = 1200


class FlashError(RuntimeError):
    """Flashing failed; the message says why and what to do."""


@dataclass(frozen=True, slots=True)
class Flashed:
    port: str
    """The bootloader's port avrdude wrote through."""
    output: str
    """avrdude's own report."""


USB_SERIAL_PATTERNS = ("ttyACM*", "cu.usbmodem*")
"""How the 32U4's USB serial ports are named (Linux, macOS)."""


def serial_ports(folder: Path = Path("/dev")) -> set[str]:
    """The USB serial ports there are now."""
    return {str(p) for pattern in USB_SERIAL_PATTERNS for p in folder.glob(pattern)}


def avrdude_command(hex_path: Path, port: str, avrdude: str = "avrdude") -> list[str]:
    """avrdude for the 32U4 through Caterina (the avr109 protocol at 57600 baud); -D: the
    bootloader erases each page as it writes it."""
    return [
        avrdude,
        "-p",
        "atmega32u4",
        "-c",
        "avr109",
        "-P",
        port,
        "-b",
        "57600",
        "-D",
        "-U",
        f"flash:w:{hex_path}:i",
    ]


def touch_reset(
    port: str,
    *,
    ports: Callable[[], set[str]] = serial_ports,
    wait_s: float = BOOTLOADER_WAIT_S,
    poll_s: float = 0.1,
) -> str:
    """The 1200-baud touch on ``port``; returns the bootloader's port once it is there (a new
    port, or the same one back after it went away)."""
    before = ports()
    try:
        with serial.Serial(port, TOUCH_BAUD):
            pass
    except serial.SerialException as exc:
        raise FlashError(f"cannot open {port}: {exc}") from None
    deadline = time.monotonic() + wait_s
    gone = False
    while time.monotonic() < deadline:
        now = ports()
        new = sorted(now - before)
        if new:
            return new[0]
        gone = gone or port not in now
        if gone and port in now:
            return port
        time.sleep(poll_s)
    raise FlashError(
        f"no bootloader on {port} after the 1200-baud reset: the board runs the robot's firmware "
        "(no USB); press its reset button and run again with --no-reset within 8 s"
    )


def explain(output: str, returncode: int) -> str | None:
    """What avrdude's ``output`` says went wrong, in a sentence; None if it flashed."""
    text = output.lower()
    if "verification mismatch" in text or "verification error" in text or "failed verification" in text:
        first = next((line.strip() for line in output.splitlines() if "mismatch" in line.lower()), "")
        return f"the flash does not read back as written ({first}): flash again, or the chip is worn"
    if "cannot open port" in text or "can't open device" in text or "unable to open programmer" in text:
        return "avrdude cannot open the port: is the board plugged in, and is the port right?"
    if "not responding" in text or "not in sync" in text or "initialization failed" in text:
        return (
            "no bootloader answered on the port: press the board's reset button and flash within 8 s "
            "(--no-reset), or the port is not the robot's"
        )
    if "invalid device signature" in text or "expected signature" in text:
        return "the chip on the port is not an ATmega32U4"
    if returncode != 0 or " error" in text:
        last = [line for line in output.strip().splitlines() if line.strip()][-3:]
        return "avrdude failed: " + " / ".join(line.strip() for line in last)
    return None


def flash(
    hex_path: Path,
    port: str,
    *,
    reset: bool = True,
    avrdude: str = "avrdude",
    ports: Callable[[], set[str]] = serial_ports,
) -> Flashed:
    """Write ``hex_path`` to the robot on ``port``; raises :class:`FlashError` with the reason."""
    if not Path(hex_path).is_file():
        raise FlashError(f"{hex_path} is not built: run make firmware")
    if shutil.which(avrdude) is None:
        raise FlashError(f"{avrdude} is not installed (Debian: apt-get install avrdude)")
    if not Path(port).exists():
        raise FlashError(f"no port {port}: is the board plugged in (ls /dev/ttyACM*)?")
    target = touch_reset(port, ports=ports) if reset else port
    result = subprocess.run(
        avrdude_command(hex_path, target, avrdude), capture_output=True, text=True, check=False
    )
    output = result.stdout + result.stderr
    problem = explain(output, result.returncode)
    if problem is not None:
        raise FlashError(f"{target}: {problem}")
    return Flashed(target, output)
