"""``arena hardware radio``: the network found through the coordinator, the robots' routers set
by remote AT commands, their addresses written down, all on the emulated table."""

from __future__ import annotations

import time

import pytest

from arena.cli import main
from emulation.table import RealTimeTwin, routers
from hardware.emulator import CoordinatorEmulator
from hardware.radio_setup import RadioSetupError, addresses_toml, router_settings
from hardware.settings import hardware_settings, with_hardware
from stack.config import load_config

pytestmark = pytest.mark.realtime


@pytest.fixture
def table(tmp_path):
    twin = RealTimeTwin(load_config("hardware_smoke"), tmp_path / "xbee")
    yield twin
    twin.close()


def test_the_routers_are_found_set_and_written_down(table, tmp_path, capsys):
    out = tmp_path / "radio.toml"
    args = [
        "hardware",
        "radio",
        "--serial",
        str(table.link),
        "--config",
        "hardware_smoke",
        "--write",
        str(out),
    ]
    assert main(args) == 0
    text = capsys.readouterr().out
    config = load_config("hardware_smoke")
    for rid, address in hardware_settings(config).xbee.addresses.items():
        line = next(line for line in text.splitlines() if address in line)
        assert f"'ROBOT{rid}': robot {rid}, RSSI -" in line
        assert "ID 0 -> 1234, AP 0 -> 1, BD 3 -> 5" in line  # the firmware's 38400 baud
        registers = table.emulator.routers[address]
        assert (registers["ID"], registers["AP"], registers["BD"]) == (
            bytes.fromhex("0000000000001234"),
            b"\1",
            b"\5",
        )
    # the file lays over a scenario as a profile, and says what the config says
    assert (
        hardware_settings(load_config("hardware_smoke", profile=out)).xbee.addresses
        == hardware_settings(config).xbee.addresses
    )
    assert main(args) == 0  # again: nothing to change
    assert text.count("as set") == 1 and capsys.readouterr().out.count("as set") == 1 + len(
        hardware_settings(config).xbee.addresses
    )


def test_an_escaped_network_gets_escaped_routers():
    config = load_config("hardware_smoke")
    config = with_hardware(config, xbee={"api_mode": "escaped"})
    assert router_settings(config)["AP"] == b"\2"


def test_a_router_that_names_no_robot_is_unpaired(tmp_path, capsys):
    modules = routers(load_config("hardware_smoke"))
    stranger = next(iter(modules))
    modules[stranger]["NI"] = b"spare"
    emulator = CoordinatorEmulator(tmp_path / "xbee", lambda a, p: None, routers=modules)
    try:
        assert main(["hardware", "radio", "--serial", str(emulator.link), "--config", "hardware_smoke"]) == 0
    finally:
        emulator.close()
    line = next(line for line in capsys.readouterr().out.splitlines() if stranger in line)
    assert "'spare': unpaired (its NI names no ROBOTn)" in line


def test_no_router_is_said_and_fails(tmp_path, capsys):
    emulator = CoordinatorEmulator(tmp_path / "xbee", lambda a, p: None)
    try:
        assert main(["hardware", "radio", "--serial", str(emulator.link), "--config", "hardware_smoke"]) == 1
    finally:
        emulator.close()
    assert "no router answered" in capsys.readouterr().out


def test_a_missing_coordinator_is_one_line(tmp_path, capsys):
    assert (
        main(["hardware", "radio", "--serial", str(tmp_path / "ttyUSB9"), "--config", "hardware_smoke"]) == 2
    )
    assert "cannot open the coordinator on" in capsys.readouterr().err


def test_a_baud_no_xbee_has_is_refused():
    config = load_config("hardware_smoke")
    firmware = hardware_settings(config).firmware.model_copy(update={"xbee_baud": 31250})
    config = with_hardware(config, firmware=firmware)
    with pytest.raises(
        RadioSetupError, match="backend.hardware.firmware.xbee_baud = 31250: an XBee has no such speed"
    ):
        router_settings(config)


def test_the_addresses_file_lists_the_paired_only():
    from hardware.radio_setup import Module

    text = addresses_toml([Module("0013A20040000012", "ROBOT2"), Module("0013A200400000FF", "spare")])
    assert text.splitlines()[1:] == ["[backend.hardware.xbee.addresses]", '"2" = "0013A20040000012"']


def test_pairing_turns_each_unnamed_robot_and_takes_the_marker_that_turned(table, tmp_path, capsys):
    config = load_config("hardware_smoke")
    for registers in table.emulator.routers.values():
        registers["NI"] = b"XBEE"  # as from the factory: the node ids name no robot
    out = tmp_path / "radio.toml"
    args = ["hardware", "radio", "--serial", str(table.link), "--config", "hardware_smoke", "--pair"]
    time.sleep(0.3)  # the stream's first frames
    assert main([*args, "--camera", table.url, "--write", str(out)]) == 0
    text = capsys.readouterr().out
    on_table = {str(r.id) for r in config.scenario.robots}  # robots 1 and 2; 3 and 4 are not there
    for rid, address in hardware_settings(config).xbee.addresses.items():
        line = next(line for line in text.splitlines() if line.startswith(f"  pairing {address}"))
        assert (f": robot {rid} " in line) == (rid in on_table), line
    paired = hardware_settings(load_config("hardware_smoke", profile=out)).xbee.addresses
    assert {rid: paired[rid] for rid in on_table} == {
        rid: hardware_settings(config).xbee.addresses[rid] for rid in on_table
    }


def test_pairing_needs_the_camera(table, capsys):
    assert main(["hardware", "radio", "--serial", str(table.link), "--pair"]) == 2
    assert "--pair needs --camera SOURCE" in capsys.readouterr().err
