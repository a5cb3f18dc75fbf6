"""Pairing without typing addresses: each unknown router's robot is told to turn in place, and
the overhead camera says which marker turned; that marker's id is the robot's.

The turn goes as the host's own commands do (WHEELS, then a STOP) straight to the router's
64-bit address, so it needs no ``backend.hardware.xbee.addresses``; a turn short of half a circle keeps the
heading's change unambiguous.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

from digi.xbee.devices import RemoteXBeeDevice, XBeeDevice
from digi.xbee.models.address import XBee64BitAddress

from hardware.camera import OpenCVCamera
from hardware.protocol import Stop, Wheels, encode
from stack.perception.pipeline import Perception

TURN_RPM = 30.0
"""Each wheel, opposite ways: about 2 rad/s for the reference robot."""
TURN_S = 0.5
COMMAND_EVERY_S = 0.05
"""Well inside the firmware's watchdog."""
SETTLE_S = 0.4
TURNED_RAD = math.radians(20.0)
"""A marker whose heading changed this much turned; others stood."""
FRAMES = 5


@dataclass(frozen=True, slots=True)
class Pairing:
    address64: str
    robot_id: int | None
    """None: no marker turned, or more than one did."""
    turned_deg: dict[int, float]
    """Every marker seen: how far it turned [deg]."""


def headings(camera: OpenCVCamera, perception: Perception, frames: int = FRAMES) -> dict[int, float]:
    """Each robot marker's heading in the newest of ``frames`` frames [rad]."""
    seen: dict[int, float] = {}
    for _ in range(frames):
        frame = camera.read()
        if frame is not None:
            for rid, pose in perception.process(frame, obstacles=False).robots.items():
                seen[rid] = pose.heading_rad
    return seen


def turn(device: XBeeDevice, address64: str, *, rpm: float = TURN_RPM, seconds: float = TURN_S) -> None:
    remote = RemoteXBeeDevice(device, XBee64BitAddress.from_hex_string(address64))
    seq = 1
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        device.send_data(remote, encode(Wheels(seq, -rpm, rpm)))
        seq += 1
        time.sleep(COMMAND_EVERY_S)
    device.send_data(remote, encode(Stop(seq)))


def pair(device: XBeeDevice, address64: str, camera: OpenCVCamera, perception: Perception) -> Pairing:
    """Turn the robot behind ``address64`` and find the marker that turned."""
    before = headings(camera, perception)
    turn(device, address64)
    time.sleep(SETTLE_S)
    after = headings(camera, perception)
    turned = {
        rid: abs(math.remainder(after[rid] - before[rid], math.tau)) for rid in before.keys() & after.keys()
    }
    movers = [rid for rid, angle in turned.items() if angle >= TURNED_RAD]
    return Pairing(
        address64,
        movers[0] if len(movers) == 1 else None,
        {rid: math.degrees(angle) for rid, angle in sorted(turned.items())},
    )
