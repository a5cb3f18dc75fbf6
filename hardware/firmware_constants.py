"""The firmware's shared constants, generated: one source of truth for robot, host and twin.

``python -m hardware.firmware_constants`` writes ``firmware/build/config.h`` from the
project's config (``[robot]``, ``[backend.hardware.firmware]``, ``[radio]``) and from
:mod:`hardware.protocol` (the version and the message types), so the firmware cannot speak
another protocol, stop at another watchdog or clip at another limit than the host and the
twin expect. Everything the firmware derives (timer tops, the UART's divisor, ticks of the
watchdog, counts to RPM) is computed here, where a value the board cannot make is refused
with the key that asked for it.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass
from pathlib import Path

from hardware.protocol import MAX_RPM, VERSION, MessageType
from hardware.settings import hardware_settings
from stack.config.schema import ArenaConfig

CLOCK_HZ = 8_000_000
"""The Fio v3's ATmega32U4 on 3.3 V runs at 8 MHz."""
TICK_TIMER_HZ = CLOCK_HZ // 8
"""Timer3 counts the clock through its prescaler of 8."""
MAX_BAUD_ERROR = 0.025
"""Beyond this the UART's bit timing drifts out of a frame (8N1) with the XBee's own error."""
ADC_COUNTS = 1024
CENTI = 100
DEFAULT_HEADER = Path("firmware/build/config.h")


class FirmwareConfigError(ValueError):
    """A config the board cannot be built for; the message names the key."""


@dataclass(frozen=True, slots=True)
class FirmwareConstants:
    protocol_version: int
    message_types: dict[str, int]
    clock_hz: int
    max_wheel_centi_rpm: int
    pid_rate_hz: int
    tick_timer_top: int
    watchdog_ticks: int
    xbee_baud: int
    xbee_ubrr: int
    xbee_escaped: bool
    rpm_per_count_per_tick: float
    pid_kp: float
    pid_ki_per_tick: float
    pid_kd_per_tick: float
    pid_integral_limit: float
    reference_alpha: float
    motor_rated_rpm: float
    motor_rated_mv: int
    battery_uv_per_count: int

    @property
    def watchdog_s(self) -> float:
        return self.watchdog_ticks / self.pid_rate_hz

    @property
    def max_wheel_rpm(self) -> float:
        return self.max_wheel_centi_rpm / CENTI


def uart_divisor(baud: int, clock_hz: int = CLOCK_HZ) -> tuple[int, float]:
    """UBRR in normal mode (16 samples a bit) for ``baud``, and the relative error it leaves."""
    ubrr = max(round(clock_hz / (16 * baud)) - 1, 0)
    return ubrr, clock_hz / (16 * (ubrr + 1)) / baud - 1


def reference_alpha(time_constant_s: float, rate_hz: int) -> float:
    """The step of the wheel loop's reference toward the setpoint each period: the discrete
    first-order lag of ``time_constant_s`` (the twin's ``robot.motor_time_constant_s``)."""
    return 1.0 if time_constant_s == 0 else 1.0 - math.exp(-1.0 / (rate_hz * time_constant_s))


def derive(config: ArenaConfig) -> FirmwareConstants:
    """The constants of the firmware for ``config``; refuses what the board cannot do."""
    robot, firmware = config.robot, hardware_settings(config).firmware
    rate = firmware.pid_rate_hz
    if TICK_TIMER_HZ % rate:
        raise FirmwareConfigError(
            f"backend.hardware.firmware.pid_rate_hz = {rate}: Timer3 ticks at {TICK_TIMER_HZ} Hz, "
            "which the rate must divide"
        )
    if robot.max_wheel_rpm > MAX_RPM:
        raise FirmwareConfigError(
            f"robot.max_wheel_rpm = {robot.max_wheel_rpm}: the protocol carries at most {MAX_RPM} RPM"
        )
    watchdog_ticks = round(robot.firmware_watchdog_s * rate)
    if not 1 <= watchdog_ticks <= 0xFFFF:
        raise FirmwareConfigError(
            f"robot.firmware_watchdog_s = {robot.firmware_watchdog_s}: {watchdog_ticks} periods of "
            f"the {rate} Hz loop; it must be 1 to 65535"
        )
    ubrr, error = uart_divisor(firmware.xbee_baud)
    if abs(error) > MAX_BAUD_ERROR or ubrr > 0xFFF:
        raise FirmwareConfigError(
            f"backend.hardware.firmware.xbee_baud = {firmware.xbee_baud}: the {CLOCK_HZ // 1_000_000} MHz "
            f"clock makes it {error:+.1%} off (at most {MAX_BAUD_ERROR:.1%}); 9600, 19200 or 38400 fit"
        )
    full_v = robot.battery.full_v
    if full_v * firmware.battery_divider > firmware.adc_reference_v:
        raise FirmwareConfigError(
            f"backend.hardware.firmware.battery_divider = {firmware.battery_divider}: a full cell "
            f"({full_v} V) puts {full_v * firmware.battery_divider:.2f} V on the ADC, above its "
            f"{firmware.adc_reference_v} V reference"
        )
    counts_per_wheel_rev = firmware.encoder_counts_per_motor_rev * firmware.gear_ratio
    return FirmwareConstants(
        protocol_version=VERSION,
        message_types={kind.name: int(kind) for kind in MessageType},
        clock_hz=CLOCK_HZ,
        max_wheel_centi_rpm=round(robot.max_wheel_rpm * CENTI),
        pid_rate_hz=rate,
        tick_timer_top=TICK_TIMER_HZ // rate - 1,
        watchdog_ticks=watchdog_ticks,
        xbee_baud=firmware.xbee_baud,
        xbee_ubrr=ubrr,
        xbee_escaped=hardware_settings(config).xbee.api_mode == "escaped",
        rpm_per_count_per_tick=60.0 * rate / counts_per_wheel_rev,
        pid_kp=firmware.pid_kp,
        pid_ki_per_tick=firmware.pid_ki / rate,
        pid_kd_per_tick=firmware.pid_kd * rate,
        pid_integral_limit=firmware.pid_integral_limit,
        reference_alpha=reference_alpha(robot.motor_time_constant_s, rate),
        motor_rated_rpm=firmware.motor_rated_rpm,
        motor_rated_mv=round(firmware.motor_rated_v * 1000),
        battery_uv_per_count=round(firmware.adc_reference_v * 1e6 / ADC_COUNTS / firmware.battery_divider),
    )


def _float(value: float) -> str:
    return f"{float(value)!r}f"


def render_header(constants: FirmwareConstants, source: str) -> str:
    """``config.h`` for ``constants``; ``source`` names the config they came from."""
    c = constants
    lines = [
        f"/* Generated by python -m hardware.firmware_constants from {source} and",
        " * hardware/protocol.py: do not edit (make firmware writes it again). */",
        "#ifndef FIRMWARE_CONFIG_H",
        "#define FIRMWARE_CONFIG_H",
        "",
        f"#define FW_PROTOCOL_VERSION {c.protocol_version}",
        *(f"#define FW_MSG_{name} 0x{value:02X}" for name, value in c.message_types.items()),
        "",
        f"#define FW_CLOCK_HZ {c.clock_hz}UL",
        f"#define FW_MAX_WHEEL_CENTI_RPM {c.max_wheel_centi_rpm}",
        f"#define FW_PID_RATE_HZ {c.pid_rate_hz}",
        f"#define FW_TICK_TIMER_TOP {c.tick_timer_top}",
        f"#define FW_WATCHDOG_TICKS {c.watchdog_ticks}",
        f"#define FW_XBEE_BAUD {c.xbee_baud}UL",
        f"#define FW_XBEE_UBRR {c.xbee_ubrr}",
        f"#define FW_XBEE_ESCAPED {int(c.xbee_escaped)}",
        "",
        f"#define FW_RPM_PER_COUNT_PER_TICK {_float(c.rpm_per_count_per_tick)}",
        f"#define FW_PID_KP {_float(c.pid_kp)}",
        f"#define FW_PID_KI_PER_TICK {_float(c.pid_ki_per_tick)}",
        f"#define FW_PID_KD_PER_TICK {_float(c.pid_kd_per_tick)}",
        f"#define FW_PID_INTEGRAL_LIMIT {_float(c.pid_integral_limit)}",
        f"#define FW_REFERENCE_ALPHA {_float(c.reference_alpha)}",
        f"#define FW_MOTOR_RATED_RPM {_float(c.motor_rated_rpm)}",
        f"#define FW_MOTOR_RATED_MV {c.motor_rated_mv}",
        f"#define FW_BATTERY_UV_PER_COUNT {c.battery_uv_per_count}UL",
        "",
        "#endif",
        "",
    ]
    return "\n".join(lines)


def write_header(config: ArenaConfig, out: Path, source: str) -> bool:
    """Write the header for ``config`` to ``out``; returns whether it changed (an unchanged
    header keeps its time stamp, so make rebuilds nothing)."""
    text = render_header(derive(config), source)
    if out.exists() and out.read_text() == text:
        return False
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text)
    return True


def main(argv: list[str] | None = None) -> int:
    from stack.config import CONFIG_DIR, ConfigError, load_config

    parser = argparse.ArgumentParser(prog="python -m hardware.firmware_constants", description=__doc__)
    parser.add_argument("--config", default=str(CONFIG_DIR / "arena.toml"), help="scenario or TOML file")
    parser.add_argument("--out", type=Path, default=DEFAULT_HEADER, help="the header to write")
    args = parser.parse_args(argv)
    try:
        config = load_config(args.config)
        changed = write_header(config, args.out, Path(args.config).name)
    except (ConfigError, FirmwareConfigError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"{args.out}: {'written' if changed else 'up to date'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
