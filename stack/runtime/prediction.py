"""Poses moved forward from their exposure to now by the commands sent since.

A loop that runs faster than its poses come (the reference's: every 12.2 ms
on maps of about 23 Hz, each some 76 ms old) steers on where each robot was.
The predictor integrates the unicycle model over the (v, w) the loop
commanded after each pose's exposure, as commanded: the radio's and the
motors' delays are not in it, so it removes most of a pose's age, not all.
"""

from __future__ import annotations

import numpy as np

from stack.geometry import wrap_angle

HISTORY = 128
"""Commands remembered: 1.5 s at a 12.2 ms period, longer than any pose's useful age."""


class PosePredictor:
    def __init__(self, n_robots: int) -> None:
        self._t = np.full(HISTORY, np.nan)
        self._v = np.zeros((HISTORY, n_robots))
        self._w = np.zeros((HISTORY, n_robots))
        self._next = 0

    def record(self, t_s: float, v: np.ndarray, w: np.ndarray) -> None:
        """The (v, w) sent to every robot at ``t_s``, in force until the next record."""
        k = self._next % HISTORY
        self._t[k], self._v[k], self._w[k] = t_s, v, w
        self._next += 1

    def predict(self, poses: np.ndarray, since_s: np.ndarray, now_s: float) -> np.ndarray:
        """(N, 3) poses moved from their times ``since_s`` (N,) to ``now_s``."""
        out = poses.copy()
        count = min(self._next, HISTORY)
        if count == 0:
            return out
        order = np.arange(self._next - count, self._next) % HISTORY
        starts = self._t[order]
        ends = np.append(starts[1:], now_s)
        recent = ends > since_s.min()  # the few commands sent since the oldest pose
        starts, ends = starts[recent], ends[recent]
        v, w = self._v[order[recent]], self._w[order[recent]]
        # (H, N): how long each command drove each robot after its pose was taken
        dt = np.clip(ends[:, None] - np.maximum(starts[:, None], since_s[None, :]), 0.0, None)
        turn = w * dt
        heading_mid = out[:, 2] + np.cumsum(turn, axis=0) - 0.5 * turn
        out[:, 0] += np.sum(v * dt * np.cos(heading_mid), axis=0)
        out[:, 1] += np.sum(v * dt * np.sin(heading_mid), axis=0)
        out[:, 2] = wrap_angle(out[:, 2] + turn.sum(axis=0))
        return out
