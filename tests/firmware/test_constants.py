"""One source of truth: the firmware, the host and the twin agree on what they share."""

from __future__ import annotations

import re

import pytest

from hardware.firmware_constants import FirmwareConfigError, derive, render_header, uart_divisor
from hardware.protocol import VERSION, MessageType
from hardware.settings import hardware_settings
from stack.config import config_from_dict
from twin.physics import TwinWorld


def test_the_firmware_speaks_the_hosts_protocol(firmware):
    built = firmware.constants()
    assert built["FW_PROTOCOL_VERSION"] == VERSION
    for kind in MessageType:
        assert built[f"FW_MSG_{kind.name}"] == int(kind), kind.name


def test_the_firmware_limits_and_watchdog_are_the_twins(firmware, base_config):
    built = firmware.constants()
    world = TwinWorld(base_config)
    assert built["FW_MAX_WHEEL_CENTI_RPM"] / 100 == world.drive.max_wheel_rpm
    watchdog_s = built["FW_WATCHDOG_TICKS"] / built["FW_PID_RATE_HZ"]
    assert watchdog_s == pytest.approx(
        base_config.robot.firmware_watchdog_s, abs=0.5 / built["FW_PID_RATE_HZ"]
    )
    assert built["FW_XBEE_ESCAPED"] == (hardware_settings(base_config).xbee.api_mode == "escaped")


def test_the_firmware_gains_and_resolution_are_the_configs(firmware, base_config):
    built, fw = firmware.constants(), hardware_settings(base_config).firmware
    rate = fw.pid_rate_hz
    assert built["FW_RPM_PER_COUNT_PER_TICK"] == pytest.approx(
        60 * rate / (fw.encoder_counts_per_motor_rev * fw.gear_ratio)
    )
    assert built["FW_PID_KP"] == pytest.approx(fw.pid_kp)
    assert built["FW_PID_KI_PER_TICK"] == pytest.approx(fw.pid_ki / rate)
    assert built["FW_PID_KD_PER_TICK"] == pytest.approx(fw.pid_kd * rate)
    assert built["FW_MOTOR_RATED_RPM"] == pytest.approx(fw.motor_rated_rpm)
    assert built["FW_MOTOR_RATED_MV"] == round(fw.motor_rated_v * 1000)


def test_a_changed_config_changes_the_header(base_config):
    text = render_header(derive(base_config), "a")
    faster = base_config.model_copy(
        update={"robot": base_config.robot.model_copy(update={"firmware_watchdog_s": 0.25})}
    )
    assert "#define FW_WATCHDOG_TICKS 25" in render_header(derive(faster), "a")
    assert "#define FW_WATCHDOG_TICKS 50" in text


def firmware_config(**firmware):
    return config_from_dict({"backend": {"hardware": {"firmware": firmware}}})


@pytest.mark.parametrize(
    "settings, words",
    [
        (
            {"xbee_baud": 115200},
            "backend.hardware.firmware.xbee_baud = 115200: the 8 MHz clock makes it +8.5% off",
        ),
        ({"pid_rate_hz": 300}, "backend.hardware.firmware.pid_rate_hz = 300: Timer3 ticks at 1000000 Hz"),
        (
            {"battery_divider": 0.9},
            "backend.hardware.firmware.battery_divider = 0.9: a full cell (4.2 V) puts 3.78 V",
        ),
    ],
)
def test_a_board_the_config_cannot_make_is_refused_by_key(settings, words):
    with pytest.raises(FirmwareConfigError, match=re.escape(words)):
        derive(firmware_config(**settings))


def test_the_uart_divisors_are_the_datasheets():
    # ATmega32U4 datasheet, table 18-9 (8 MHz, U2X = 0)
    assert uart_divisor(38400) == (12, pytest.approx(0.0016, abs=1e-4))
    assert uart_divisor(9600)[0] == 51
    assert uart_divisor(57600) == (8, pytest.approx(-0.035, abs=1e-3))


def test_the_generator_writes_the_header_once_and_says_so(tmp_path, capsys):
    from hardware.firmware_constants import main

    out = tmp_path / "build" / "config.h"
    assert main(["--out", str(out)]) == 0
    assert "#define FW_PROTOCOL_VERSION 1" in out.read_text()
    assert main(["--out", str(out)]) == 0
    assert capsys.readouterr().out.splitlines() == [f"{out}: written", f"{out}: up to date"]


def test_the_generator_names_the_key_it_cannot_build(tmp_path, capsys):
    from hardware.firmware_constants import main
    from stack.config import CONFIG_DIR

    config = tmp_path / "fast_radio.toml"
    config.write_text(
        f'include = "{(CONFIG_DIR / "arena.toml").as_posix()}"\n'
        "[backend.hardware.firmware]\nxbee_baud = 115200\n"
    )
    assert main(["--config", str(config), "--out", str(tmp_path / "config.h")]) == 2
    assert "backend.hardware.firmware.xbee_baud = 115200" in capsys.readouterr().err
    assert not (tmp_path / "config.h").exists()
