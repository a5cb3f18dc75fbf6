"""The fleet: the robots' geometry and limits, their batteries, how each is built where it
differs, and the radio link to them (both backends read these).

The backends' own settings (the twin's physics and camera, the hardware's XBee and firmware)
are theirs: ``[backend.twin]`` (``twin/settings.py``), ``[backend.hardware]``
(``hardware/settings.py``).
"""

from __future__ import annotations

from typing import Annotated

from pydantic import Field

from stack.config.base import ConfigModel, NonNegative, Positive, Probability


class BatteryConfig(ConfigModel):
    full_v: Positive = 4.2
    """Cell voltage when full [V]."""
    empty_v: Positive = 3.6
    """Cell voltage when empty [V]."""
    capacity_mah: Positive = 400.0
    """Charge of a full battery [mAh]."""
    idle_current_a: NonNegative = 0.08
    """Current drawn by the board and radio [A]."""
    motor_current_a: NonNegative = 0.25
    """Current drawn by one motor at full speed [A], proportional to |speed|."""
    initial_soc: Probability = 1.0
    """State of charge at the start of a run (0 empty .. 1 full)."""


class RobotUnit(ConfigModel):
    """One robot as built, where it differs from the fleet's nominal robot (``[robot.units.<id>]``):
    the twin builds that robot so, and ``arena sysid`` measures it."""

    wheel_radius_m: tuple[Positive, Positive] | None = None
    """(left, right) wheel radii [m]; unset: ``robot.wheel_radius_m``, or on the twin drawn
    (``backend.twin.robot.wheel_radius_spread``)."""
    motor_gain: tuple[Positive, Positive] | None = None
    """(left, right): the fraction of a speed setpoint each wheel's motor reaches; unset: 1, or
    on the twin drawn (``backend.twin.robot.motor_gain_spread``)."""


class RobotConfig(ConfigModel):
    """Geometry and limits shared by every robot of the fleet."""

    body_size_m: Positive = 0.06
    """Side of the square body [m]."""
    wheel_radius_m: Positive = 0.016
    """[m]"""
    wheel_base_m: Positive = 0.05
    """Separation of the two wheels [m]."""
    max_wheel_rpm: Annotated[float, Field(gt=0, le=10_000)] = 150.0
    """Fastest wheel speed; a faster command scales both wheels down, keeping the curvature [RPM]."""
    motor_time_constant_s: NonNegative = 0.05
    """First-order lag of the on-board wheel-speed loop; 0 means none [s]."""
    motor_dead_band_rpm: NonNegative = 0.0
    """The twin: a wheel setpoint smaller than this does not turn the wheel (the motor's
    static friction and the on-board loop's resolution) [RPM]."""
    wheel_slip: Annotated[float, Field(ge=0, lt=1)] = 0.0
    """The twin: fraction of a wheel's speed lost to slip on the table."""
    control_offset_m: Positive = 0.03
    """Offset of the inverse-kinematics control point ahead of the axle [m]."""
    marker_paper_m: Positive = 0.05
    """Side of the white paper square the marker is printed on [m]."""
    firmware_watchdog_s: Positive = 0.5
    """A robot stops by itself when no command arrived for this long [s]."""
    battery: BatteryConfig = BatteryConfig()
    units: dict[str, RobotUnit] = {}
    """Robot id -> how that robot is built, where it is not the nominal robot."""


class RadioConfig(ConfigModel):
    """The radio link as the stack sees it; the twin simulates it, the hardware backend drives
    an XBee (the coordinator's own settings: ``[backend.hardware.xbee]``)."""

    frame_spacing_s: NonNegative = 0.010
    """Pause between two transmissions of the coordinator [s]."""
    latency_s: NonNegative = 0.004
    """Time from the start of a transmission to its delivery [s]."""
    latency_jitter_s: NonNegative = 0.002
    """Uniform extra delay in [0, jitter] [s]."""
    loss_prob: Probability = 0.0
    """Probability that a frame is lost (its delivery status then says so)."""
    unreachable_after: Annotated[int, Field(ge=1, le=1000)] = 5
    """A robot whose frames failed this many times in a row is reported unreachable."""
