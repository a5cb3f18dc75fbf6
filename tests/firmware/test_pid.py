"""The wheel-speed loop: its step response on a modelled motor, anti-windup, the brake."""

from __future__ import annotations

import ctypes

import numpy as np
import pytest

from hardware.settings import hardware_settings
from tests.firmware.motor_model import Motor
from tests.firmware.native import WheelPid


@pytest.fixture
def loop(firmware, base_config):
    fw = hardware_settings(base_config).firmware
    pid = WheelPid()
    firmware.lib.wheel_pid_init(ctypes.byref(pid))

    def run(setpoints_rpm, supply_v=3.9, motor=None):
        motor = motor or Motor(
            fw.motor_rated_rpm, fw.motor_rated_v, supply_v, fw.encoder_counts_per_motor_rev * fw.gear_ratio
        )
        period = 1.0 / fw.pid_rate_hz
        counts, rpm, duty, integral = 0, [], [], []
        for setpoint in setpoints_rpm:
            d = firmware.lib.wheel_pid_step(
                ctypes.byref(pid), round(setpoint * 100), counts, round(supply_v * 1000)
            )
            counts = motor.run(d, period)
            rpm.append(motor.rpm)
            duty.append(d)
            integral.append(pid.integral)
        return np.array(rpm), np.array(duty), np.array(integral)

    run.rate_hz = fw.pid_rate_hz
    run.pid = pid
    return run


def test_a_step_follows_the_twins_first_order_lag(loop, base_config):
    n = loop.rate_hz  # one second
    rpm, duty, _ = loop([80.0] * n)
    tau_s = base_config.robot.motor_time_constant_s
    t_s = np.arange(1, n + 1) / loop.rate_hz
    twin = 80.0 * (1.0 - np.exp(-t_s / tau_s))
    assert np.sqrt(np.mean((rpm - twin) ** 2)) < 0.04 * 80.0
    settled = rpm[n // 2 :]
    assert settled.mean() == pytest.approx(80.0, rel=0.005)
    assert np.abs(settled - 80.0).max() < 4.0  # the encoder's counts per period, no more
    assert rpm.max() < 80.0 * 1.06


def test_a_slower_motor_than_the_model_still_settles(loop, base_config):
    fw = hardware_settings(base_config).firmware
    slow = Motor(
        fw.motor_rated_rpm, fw.motor_rated_v, 3.9, fw.encoder_counts_per_motor_rev * fw.gear_ratio, 0.08
    )
    rpm, _, _ = loop([80.0] * loop.rate_hz, motor=slow)
    assert rpm[loop.rate_hz // 2 :].mean() == pytest.approx(80.0, rel=0.01)
    assert rpm.max() < 80.0 * 1.15  # it lags the model, and the integral makes that up


@pytest.mark.parametrize("setpoint", [-120.0, -30.0, 15.0, 100.0])
def test_either_direction_and_any_speed_settles(loop, setpoint):
    rpm, duty, _ = loop([setpoint] * loop.rate_hz)
    assert rpm[-loop.rate_hz // 2 :].mean() == pytest.approx(setpoint, rel=0.02)
    assert np.sign(duty[-1]) == np.sign(setpoint)


def test_a_weak_battery_is_made_up_for(loop):
    rpm, duty, _ = loop([100.0] * loop.rate_hz, supply_v=3.6)
    assert rpm[-loop.rate_hz // 2 :].mean() == pytest.approx(100.0, rel=0.02)
    assert duty[-loop.rate_hz // 2 :].mean() == pytest.approx(100.0 / (150.0 * 3.6 / 4.5), rel=0.02)


def test_the_integral_does_not_wind_up_while_the_motor_cannot_follow(loop, base_config):
    # 150 RPM on a 3.6 V cell: the motor reaches 120 at full duty; two seconds of that
    rpm, duty, integral = loop([150.0] * (2 * loop.rate_hz) + [60.0] * loop.rate_hz, supply_v=3.6)
    saturated = slice(loop.rate_hz // 2, 2 * loop.rate_hz)
    assert np.all(duty[saturated] == 1.0)
    assert np.all(np.abs(integral) <= hardware_settings(base_config).firmware.pid_integral_limit + 1e-6)
    assert np.ptp(integral[saturated]) < 1e-6  # frozen while saturated
    after = rpm[2 * loop.rate_hz :]
    back = np.argmax(np.abs(after - 60.0) < 5.0) / loop.rate_hz
    assert back < 0.2  # comes down at once, no windup to unwind
    assert after[loop.rate_hz // 2 :].mean() == pytest.approx(60.0, rel=0.02)


def test_a_zero_setpoint_brakes_at_once_and_clears_the_loop(loop):
    rpm, duty, integral = loop([100.0] * 50 + [0.0] * 5)
    assert duty[50] == 0.0 and integral[50] == 0.0
    assert rpm[-1] < rpm[49] * 0.5


def test_counts_become_rpm(firmware, base_config):
    fw = hardware_settings(base_config).firmware
    per_rev = fw.encoder_counts_per_motor_rev * fw.gear_ratio
    counts = round(per_rev / fw.pid_rate_hz)  # one wheel turn per second
    assert firmware.lib.wheel_rpm_from_counts(counts) == pytest.approx(
        60.0 * counts * fw.pid_rate_hz / per_rev
    )
