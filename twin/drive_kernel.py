"""The twin's wheels, compiled: every physics step, each robot's motor lag, then its control
body's velocity from its wheel speeds (a kernel module of its own, compiled ahead of time
with the others: :mod:`stack.compiled`)."""

from __future__ import annotations

import math

from stack.compiled import entry


@entry("void(f8[:, ::1], i8[::1], i8[::1], f8[:, ::1], f8[:, ::1], f8, f8[:, ::1], f8[:, ::1], i8, i8)")
def drive_control_bodies(table, rows, controls, wheels, targets, lag, to_vwh, ratio, angle, velocity):
    """One step of the motor lag, then each control body's velocity from the wheel speeds
    (each wheel's rim speed scaled by its radius over the nominal one, ``ratio``).

    ``table`` is pymunk's batch table of (angle, velocity, angular velocity) rows, with the
    angle in column ``angle`` and the velocity's x, y and the angular velocity from column
    ``velocity`` on; the control body takes the robot's midpoint heading over the step, so
    that a free robot follows the arc of its wheel speeds.
    """
    for i in range(wheels.shape[0]):
        left = wheels[i, 0] + lag * (targets[i, 0] - wheels[i, 0])
        right = wheels[i, 1] + lag * (targets[i, 1] - wheels[i, 1])
        wheels[i, 0] = left
        wheels[i, 1] = right
        left *= ratio[i, 0]
        right *= ratio[i, 1]
        v = left * to_vwh[0, 0] + right * to_vwh[1, 0]
        w = left * to_vwh[0, 1] + right * to_vwh[1, 1]
        heading = table[rows[i], angle] + left * to_vwh[0, 2] + right * to_vwh[1, 2]
        k = controls[i]
        table[k, velocity] = v * math.cos(heading)
        table[k, velocity + 1] = v * math.sin(heading)
        table[k, velocity + 2] = w
