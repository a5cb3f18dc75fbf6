"""A simple battery discharge model: charge drawn by the board and the motors.

Voltage falls linearly with the state of charge from ``full_v`` (charged) to
``empty_v`` (empty), the range the reference's GUI showed as 100..0 %.
"""

from __future__ import annotations

import numpy as np

from stack.config.schema import BatteryConfig


class BatteryModel:
    def __init__(self, config: BatteryConfig, n_robots: int) -> None:
        self.config = config
        self.soc = np.full(n_robots, config.initial_soc)
        """State of charge per robot, 1 full .. 0 empty."""
        self._capacity_as = config.capacity_mah * 3.6  # ampere-seconds
        self.sag = np.zeros(n_robots)
        """Per robot, the fraction of the voltage range lost to a sagging battery (0: none)."""

    def drain(self, wheel_load: np.ndarray, dt_s: float) -> None:
        """Draw charge for ``dt_s`` seconds; ``wheel_load`` is (N, 2) of |speed| / max."""
        current_a = self.config.idle_current_a + self.config.motor_current_a * wheel_load.sum(axis=1)
        self.soc = np.maximum(self.soc - current_a * dt_s / self._capacity_as, 0.0)

    def volts(self) -> np.ndarray:
        c = self.config
        return c.empty_v + (c.full_v - c.empty_v) * (self.soc - self.sag)
