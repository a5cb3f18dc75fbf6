"""The pose predictor's integration, compiled (:mod:`stack.compiled`): each pose moved by the
commands sent since it was taken. It runs every control tick for every robot; as numpy calls on
a few robots' tiny arrays it was 12 % of a truth-fed tick of four robots, the calls' own cost
most of it."""

from __future__ import annotations

import math

import numpy as np

from stack.compiled import entry


@entry("void(f8[::1], f8[:, :, ::1], f8[:, :, ::1], i8, f8[:, ::1], f8[::1], f8, f8, f8[:, ::1])")
def move_poses(t, u, y, n, poses, first, now, lag, out):
    """``out[r]``: pose ``poses[r]`` moved by the commands ``u[:n]`` (each ``(v, w)`` of every
    robot, sent at ``t[k]``, in force until ``t[k + 1]`` or ``now``) from ``first[r]`` on.

    With ``lag`` > 0 the wheels' speed is first-order lagged: from ``y[k]``, where it stood
    when command k came, towards ``u[k]``. Each stretch is integrated along the arc's mean
    heading (exact for constant speeds); headings come out wrapped to (-pi, pi]."""
    earliest = np.inf
    for r in range(first.shape[0]):
        earliest = min(earliest, first[r])
    # the command in force at the oldest pose's time (the first if none was), and those after
    i0 = n - 1
    while i0 > 0 and t[i0] > earliest:
        i0 -= 1
    for r in range(poses.shape[0]):
        x, yy, heading = poses[r, 0], poses[r, 1], poses[r, 2]
        for k in range(i0, n):
            end = t[k + 1] if k + 1 < n else now
            begun = max(t[k], first[r])
            dt = max(end - begun, 0.0)
            run = u[k, 0, r] * dt
            turn = u[k, 1, r] * dt
            if lag > 0.0:
                behind = math.exp((t[k] - begun) / lag) * lag * -math.expm1(-dt / lag)
                run += (y[k, 0, r] - u[k, 0, r]) * behind
                turn += (y[k, 1, r] - u[k, 1, r]) * behind
            mid = heading + 0.5 * turn
            x += run * math.cos(mid)
            yy += run * math.sin(mid)
            heading += turn
        out[r, 0] = x
        out[r, 1] = yy
        out[r, 2] = math.pi - (math.pi - heading) % (2.0 * math.pi)
