"""A geared DC motor for the wheel loop's tests: first order from duty to speed, the speed in
proportion to the supply, and the shaft's angle as whole encoder counts."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass
class Motor:
    rated_rpm: float
    """Wheel speed at full duty and the rated supply [RPM]."""
    rated_v: float
    supply_v: float
    counts_per_rev: float
    time_constant_s: float = 0.03
    rpm: float = 0.0
    angle_counts: float = 0.0

    def run(self, duty: float, duration_s: float, substeps: int = 20) -> int:
        """Drive at ``duty`` for ``duration_s``; returns the whole counts the encoder moved."""
        before = math.floor(self.angle_counts)
        dt = duration_s / substeps
        target = duty * self.rated_rpm * self.supply_v / self.rated_v
        decay = math.exp(-dt / self.time_constant_s)
        for _ in range(substeps):
            self.rpm = target + (self.rpm - target) * decay
            self.angle_counts += self.rpm / 60.0 * self.counts_per_rev * dt
        return math.floor(self.angle_counts) - before
