"""Poses moved forward by the commands sent since their exposure.

A loop that runs faster than its poses come (the reference's: every 12.2 ms
on maps of about 23 Hz, each some 76 ms old) steers on where each robot was.
The predictor integrates the unicycle model over the (v, w) the loop
commanded after each pose's exposure.

Moved to *now*, as commanded (``timing.pose_prediction = "now"``), the
radio's and the motors' delays are not in the prediction: it removes most of
a pose's age, not all. Moved to the *wheels* (``"wheels"``, the default) it
is a Smith predictor: each pose is moved on to where the robot will be when
the command sent now reaches its wheels (``lead_s``: the radio's delay, as its
delivery statuses measure it, :mod:`stack.runtime.radio_delays`), through the
commands already on their way and the wheels' first-order lag (``lag_s``).
A heading loop on such poses sees no dead time. On the twin built as
``hidden_table`` (a 90 ms wheel lag), the heading PID brought all four robots
of ``four_robots`` home with 90 ms of pose latency and none with 120 ms, each
turning to and fro in place for good; on poses moved to the wheels, all four
with 400 ms.
"""

from __future__ import annotations

import math

import numpy as np

from stack.geometry import wrap_angle

HISTORY = 128
"""Commands remembered: 1.5 s at a 12.2 ms period, longer than any pose's useful age."""


class PosePredictor:
    def __init__(self, n_robots: int, *, lead_s: np.ndarray | float = 0.0, lag_s: float = 0.0) -> None:
        self.lead_s = np.broadcast_to(np.asarray(lead_s, dtype=float), (n_robots,)).copy()
        """(N,) from a command's sending to its reaching each robot's wheels [s]."""
        self.lag_s = lag_s
        """The wheels' first-order time constant [s] (0: they follow at once)."""
        self._t = np.full(HISTORY, np.nan)
        self._v = np.zeros((HISTORY, n_robots))
        self._w = np.zeros((HISTORY, n_robots))
        self._v0 = np.zeros((HISTORY, n_robots))
        self._w0 = np.zeros((HISTORY, n_robots))
        """The lagged (v, w) the wheels had reached when each command came [m/s, rad/s]."""
        self._next = 0

    def record(self, t_s: float, v: np.ndarray, w: np.ndarray) -> None:
        """The (v, w) sent to every robot at ``t_s``, in force until the next record."""
        k = self._next % HISTORY
        if self._next:
            j = (self._next - 1) % HISTORY
            keep = math.exp(-(t_s - self._t[j]) / self.lag_s) if self.lag_s > 0 else 0.0
            self._v0[k] = self._v[j] + (self._v0[j] - self._v[j]) * keep
            self._w0[k] = self._w[j] + (self._w0[j] - self._w[j]) * keep
        self._t[k], self._v[k], self._w[k] = t_s, v, w
        self._next += 1

    def predict(
        self, poses: np.ndarray, since_s: np.ndarray, now_s: float, *, to_wheels: bool = False
    ) -> np.ndarray:
        """(N, 3) poses taken at ``since_s`` (N,), moved to ``now_s`` by the commands sent
        since, as commanded; ``to_wheels``: moved on to ``now_s + lead_s``, when a command
        sent now reaches the wheels, by the commands sent from ``since_s - lead_s`` through
        the wheels' lag."""
        out = poses.copy()
        count = min(self._next, HISTORY)
        if count == 0:
            return out
        order = np.arange(self._next - count, self._next) % HISTORY
        starts = self._t[order]
        ends = np.append(starts[1:], now_s)
        first = since_s - self.lead_s if to_wheels else since_s
        recent = ends > first.min()  # the few commands sent since the oldest pose
        starts, ends = starts[recent], ends[recent]
        picked = order[recent]
        v, w = self._v[picked], self._w[picked]
        # (H, N): when each command began to drive each robot after its pose was taken, and how long
        begun = np.maximum(starts[:, None], first[None, :])
        dt = np.clip(ends[:, None] - begun, 0.0, None)
        if to_wheels and self.lag_s > 0:
            keep = np.exp(-(begun - starts[:, None]) / self.lag_s)
            turn = _lagged_integral(dt, w, w + (self._w0[picked] - w) * keep, self.lag_s)
            run = _lagged_integral(dt, v, v + (self._v0[picked] - v) * keep, self.lag_s)
        else:
            turn, run = w * dt, v * dt
        heading_mid = out[:, 2] + np.cumsum(turn, axis=0) - 0.5 * turn
        out[:, 0] += np.sum(run * np.cos(heading_mid), axis=0)
        out[:, 1] += np.sum(run * np.sin(heading_mid), axis=0)
        out[:, 2] = wrap_angle(out[:, 2] + turn.sum(axis=0))
        return out


def _lagged_integral(dt: np.ndarray, u: np.ndarray, y0: np.ndarray, lag_s: float) -> np.ndarray:
    """The integral over ``dt`` of a first-order lagged speed going from ``y0`` towards ``u``."""
    return u * dt + (y0 - u) * lag_s * (1.0 - np.exp(-dt / lag_s))
