"""The hardware's own settings, ``[backend.hardware]``: the coordinator XBee's, and the
reference robot's firmware and board.

The hardware's backend names :class:`HardwareSettings` in its registry line
(``run/backends.py``), so the config checks ``[backend.hardware]`` against it without
importing the drivers: this module imports no serial port nor XBee library. The hardware
reads its settings with :func:`hardware_settings`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Annotated, Any, Literal

from pydantic import Field

from stack.config.base import ConfigModel, NonNegative, PluginSettings, Positive

if TYPE_CHECKING:
    from stack.config.schema import ArenaConfig

NAME = "hardware"
"""The hardware's name in the backend registry, and so its table: ``[backend.hardware]``."""


class XBeeSettings(ConfigModel):
    """The coordinator XBee on the host's serial port, and the robots' modules it talks to."""

    addresses: dict[str, str] = {}
    """Robot id -> its XBee's 64-bit address as 16 hex digits."""
    api_mode: Literal["api", "escaped"] = "api"
    """The coordinator's API mode (its AP register: 1 plain, 2 escaped); checked when the port opens."""
    baud: Annotated[int, Field(ge=1200, le=4_000_000)] = 115200
    """Serial speed to the coordinator (9600 does not carry four robots at 20 Hz)."""
    status_timeout_s: Annotated[float, Field(gt=0, le=5)] = 0.2
    """How long the XBee radio waits for a frame's transmit status before it counts the frame
    lost and sends the next. Frames go one after another, so a wait as long as the firmware's
    watchdog stops every robot: keep it well below ``robot.firmware_watchdog_s`` [s]."""


class FirmwareConfig(ConfigModel):
    """The reference robot's firmware and board (``[backend.hardware.firmware]``): ``make firmware`` bakes
    these into the firmware's header (``python -m hardware.firmware_constants``); the host and
    the twin do not read them."""

    xbee_baud: Annotated[int, Field(ge=1200, le=250_000)] = 38400
    """Serial speed between the board and its XBee (the router's BD); the 8 MHz clock must
    make it within 2.5 % (9600, 19200, 38400) [baud]."""
    gear_ratio: Positive = 100.0
    """Motor turns per wheel turn."""
    encoder_counts_per_motor_rev: Annotated[int, Field(gt=0)] = 12
    """Quadrature edges (both channels, both edges) per motor shaft turn."""
    pid_rate_hz: Annotated[int, Field(ge=20, le=1000)] = 100
    """Rate of the wheel-speed loop and of the watchdog's clock [Hz]."""
    pid_kp: NonNegative = 0.01
    """Proportional gain [duty / RPM]."""
    pid_ki: NonNegative = 0.2
    """Integral gain [duty / (RPM s)]."""
    pid_kd: NonNegative = 0.0
    """Derivative gain, on the measured speed [duty s / RPM]."""
    pid_integral_limit: Annotated[float, Field(gt=0, le=1)] = 0.5
    """Largest share of the duty the integral may hold [duty]."""
    motor_rated_rpm: Positive = 150.0
    """Wheel speed at full duty and ``motor_rated_v`` [RPM]."""
    motor_rated_v: Positive = 4.5
    """[V]"""
    adc_reference_v: Positive = 3.3
    """The ADC's reference, the board's regulated supply (AVCC) [V]."""
    battery_divider: Annotated[float, Field(gt=0, le=1)] = 0.5
    """Voltage at the ADC pin over the cell's voltage."""


class HardwareSettings(PluginSettings):
    """The hardware's own settings (the table ``[backend.hardware]``)."""

    xbee: XBeeSettings = XBeeSettings()
    firmware: FirmwareConfig = FirmwareConfig()


def hardware_settings(config: ArenaConfig) -> HardwareSettings:
    """The hardware's settings in ``config`` (its ``[backend.hardware]`` table over the defaults)."""
    return config.backend.settings(HardwareSettings, NAME)


def with_hardware(config: ArenaConfig, **tables: Any) -> ArenaConfig:
    """``config`` with tables of ``[backend.hardware]`` replaced (``xbee=XBeeSettings(...)``), or
    updated key by key where given as a dict (``xbee={"api_mode": "escaped"}``)."""
    hardware = hardware_settings(config)
    update = {
        name: getattr(hardware, name).model_copy(update=value) if isinstance(value, dict) else value
        for name, value in tables.items()
    }
    backend = config.backend.model_copy(update={NAME: hardware.model_copy(update=update)})
    return config.model_copy(update={"backend": backend})
