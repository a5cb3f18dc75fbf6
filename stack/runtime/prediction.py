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

from stack.runtime.prediction_kernel import move_poses

HISTORY = 128
"""Commands remembered: 1.5 s at a 12.2 ms period, longer than any pose's useful age."""


class PosePredictor:
    def __init__(self, n_robots: int, *, lead_s: np.ndarray | float = 0.0, lag_s: float = 0.0) -> None:
        self.lead_s = np.broadcast_to(np.asarray(lead_s, dtype=float), (n_robots,)).copy()
        """(N,) from a command's sending to its reaching each robot's wheels [s]."""
        self.lag_s = lag_s
        """The wheels' first-order time constant [s] (0: they follow at once)."""
        # the history runs on in a buffer twice as long, its last HISTORY moved to the front
        # when full: the commands stay in order, and the recent ones are a slice
        self._t = np.zeros(2 * HISTORY)
        self._u = np.zeros((2 * HISTORY, 2, n_robots))
        """Each command's (v, w) [m/s, rad/s]."""
        self._y = np.zeros((2 * HISTORY, 2, n_robots))
        """The lagged (v, w) the wheels had reached when each command came [m/s, rad/s]."""
        self._n = 0

    def record(self, t_s: float, v: np.ndarray, w: np.ndarray) -> None:
        """The (v, w) sent to every robot at ``t_s``, in force until the next record."""
        if self._n == 2 * HISTORY:
            for history in (self._t, self._u, self._y):
                history[:HISTORY] = history[HISTORY:]
            self._n = HISTORY
        k = self._n
        if k:
            keep = math.exp(-(t_s - self._t[k - 1]) / self.lag_s) if self.lag_s > 0 else 0.0
            u = self._u[k - 1]
            np.add(u, (self._y[k - 1] - u) * keep, out=self._y[k])
        self._t[k] = t_s
        self._u[k, 0], self._u[k, 1] = v, w
        self._n = k + 1

    def predict(
        self, poses: np.ndarray, since_s: np.ndarray, now_s: float, *, to_wheels: bool = False
    ) -> np.ndarray:
        """(N, 3) poses taken at ``since_s`` (N,), moved to ``now_s`` by the commands sent
        since, as commanded; ``to_wheels``: moved on to ``now_s + lead_s``, when a command
        sent now reaches the wheels, by the commands sent from ``since_s - lead_s`` through
        the wheels' lag."""
        out = poses.copy()
        if self._n:
            first = since_s - self.lead_s if to_wheels else since_s
            lag = self.lag_s if to_wheels else 0.0
            move_poses(self._t, self._u, self._y, self._n, poses, first, now_s, lag, out)
        return out
