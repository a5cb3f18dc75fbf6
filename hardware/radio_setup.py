"""Radio bring-up: the network found through the coordinator, every module set as the config
and the firmware need it, and the robots' addresses written down.

digi-xbee discovers the network (node discovery: each router's 64-bit address and node id)
and sets the modules: the coordinator through its port, each robot's router by remote AT
commands. A router gets the PAN ID, the API mode the robots' firmware was built for
(``backend.hardware.xbee.api_mode``) and the serial speed it runs its UART at
(``backend.hardware.firmware.xbee_baud``); the coordinator the PAN ID and
``backend.hardware.xbee.api_mode``, at the ``backend.hardware.xbee.baud`` it was opened at.
Changes are written to the modules' flash (WR) and applied (AC). A router whose node id
names a robot (``ROBOT3``) is that robot; the others are unpaired, until the camera pairs
them (:mod:`hardware.radio_pairing`).
"""

from __future__ import annotations

import re
import time
from dataclasses import dataclass, field
from pathlib import Path

from digi.xbee.devices import RemoteXBeeDevice, XBeeDevice
from digi.xbee.exception import XBeeException

from hardware.settings import hardware_settings
from stack.config.schema import ArenaConfig

PAN_ID = 0x1234
"""The reference network's PAN ID."""
BAUD_CODES = {1200: 0, 2400: 1, 4800: 2, 9600: 3, 19200: 4, 38400: 5, 57600: 6, 115200: 7, 230400: 8}
"""The XBee's BD register for each serial speed."""
API_MODES = {"api": 1, "escaped": 2}
ROBOT_NODE_ID = re.compile(r"^ROBOT(\d+)$", re.IGNORECASE)
DISCOVERY_TIMEOUT_S = 10.0


class RadioSetupError(RuntimeError):
    """The network cannot be set up; the message says which module and why."""


@dataclass
class Module:
    address64: str
    node_id: str
    rssi_dbm: float | None = None
    changed: list[str] = field(default_factory=list)
    """The registers set, as ``"ID 0 -> 1234"``."""
    paired_id: int | None = None
    """The robot the camera saw turn when this module's robot was told to (``--pair``)."""

    @property
    def robot_id(self) -> int | None:
        """The paired robot, else the one its node id names (``ROBOT3``)."""
        if self.paired_id is not None:
            return self.paired_id
        match = ROBOT_NODE_ID.match(self.node_id.strip())
        return int(match.group(1)) if match else None


def _code(value: int, length: int) -> bytes:
    return value.to_bytes(length, "big")


def router_settings(config: ArenaConfig, pan_id: int = PAN_ID) -> dict[str, bytes]:
    baud = hardware_settings(config).firmware.xbee_baud
    if baud not in BAUD_CODES:
        speeds = ", ".join(map(str, BAUD_CODES))
        raise RadioSetupError(
            f"backend.hardware.firmware.xbee_baud = {baud}: an XBee has no such speed ({speeds})"
        )
    return {
        "ID": _code(pan_id, 8),
        "AP": _code(API_MODES[hardware_settings(config).xbee.api_mode], 1),
        "BD": _code(BAUD_CODES[baud], 1),
        "CE": _code(0, 1),
    }


def coordinator_settings(config: ArenaConfig, pan_id: int = PAN_ID) -> dict[str, bytes]:
    return {
        "ID": _code(pan_id, 8),
        "AP": _code(API_MODES[hardware_settings(config).xbee.api_mode], 1),
        "CE": _code(1, 1),
    }


def _same(have: bytes | None, want: bytes) -> bool:
    return have is not None and int.from_bytes(have, "big") == int.from_bytes(want, "big")


def _apply(device: XBeeDevice | RemoteXBeeDevice, wanted: dict[str, bytes], changed: list[str]) -> None:
    for register, value in wanted.items():
        have = device.get_parameter(register)
        if not _same(have, value):
            device.set_parameter(register, value)
            before = have.hex().upper().lstrip("0") or "0" if have else "?"
            changed.append(f"{register} {before} -> {value.hex().upper().lstrip('0') or '0'}")
    if changed:
        device.write_changes()
        device.apply_changes()


def discover(device: XBeeDevice, timeout_s: float = DISCOVERY_TIMEOUT_S) -> list[RemoteXBeeDevice]:
    network = device.get_network()
    network.clear()
    network.start_discovery_process()
    deadline = time.monotonic() + timeout_s
    while network.is_discovery_running():
        if time.monotonic() > deadline:
            network.stop_discovery_process()
            break
        time.sleep(0.05)
    return list(network.get_devices())


def bring_up(device: XBeeDevice, config: ArenaConfig, pan_id: int = PAN_ID) -> tuple[Module, list[Module]]:
    """Set the coordinator on ``device`` and every router it finds; returns them as set."""
    coordinator = Module(str(device.get_64bit_addr()), device.get_node_id() or "")
    routers = []
    try:
        for remote in discover(device):
            module = Module(str(remote.get_64bit_addr()), remote.get_node_id() or "")
            try:
                _apply(remote, router_settings(config, pan_id), module.changed)
                db = remote.get_parameter("DB")
                module.rssi_dbm = -float(db[0]) if db else None
            except XBeeException as exc:
                raise RadioSetupError(f"router {module.address64} ({module.node_id}): {exc}") from None
            routers.append(module)
        _apply(device, coordinator_settings(config, pan_id), coordinator.changed)
    except XBeeException as exc:
        raise RadioSetupError(f"coordinator: {exc}") from None
    return coordinator, routers


def addresses_toml(routers: list[Module]) -> str:
    """A partial config with ``[backend.hardware.xbee.addresses]`` of every router that names its robot, to
    lay over a scenario (``--profile``)."""
    lines = ["# written by arena hardware radio", "[backend.hardware.xbee.addresses]"]
    for module in sorted((m for m in routers if m.robot_id is not None), key=lambda m: m.robot_id or 0):
        lines.append(f'"{module.robot_id}" = "{module.address64.upper()}"')
    return "\n".join(lines) + "\n"


def write_addresses(routers: list[Module], out: Path) -> None:
    out.write_text(addresses_toml(routers))
