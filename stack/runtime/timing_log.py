"""The loop's timing as it ran: how often it iterated, how often poses came, how old they were
when used. The same figures on the twin (its timing model) and on the table (measured)."""

from __future__ import annotations

import math

import numpy as np


class TimingLog:
    def __init__(self) -> None:
        self.ticks = 0
        self.updates = 0
        self._first_s = math.nan
        self._last_s = math.nan
        self._last_frame_s = -math.inf
        self._age_sum = 0.0
        self._age_count = 0
        self._age_max = 0.0

    def tick(self, now_s: float, last_frame_s: float, last_seen_s: np.ndarray, seen: np.ndarray) -> None:
        if self.ticks == 0:
            self._first_s = now_s
        self._last_s = now_s
        self.ticks += 1
        if last_frame_s != self._last_frame_s:
            self.updates += 1
            self._last_frame_s = last_frame_s
        if seen.any():
            ages = now_s - last_seen_s[seen]
            self._age_sum += float(ages.sum())
            self._age_count += int(ages.size)
            self._age_max = max(self._age_max, float(ages.max()))

    def as_json(self) -> dict[str, float | None]:
        span = self._last_s - self._first_s
        return {
            "control_period_s": span / (self.ticks - 1) if self.ticks > 1 else None,
            "pose_rate_hz": (self.updates - 1) / span if self.updates > 1 and span > 0 else None,
            "pose_age_mean_s": self._age_sum / self._age_count if self._age_count else None,
            "pose_age_max_s": self._age_max if self._age_count else None,
        }
