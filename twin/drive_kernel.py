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


@entry("void(f8[:, ::1], i8[::1], i8[::1], f8[:, ::1])")
def read_state(table, rows, columns, out):
    """Each robot's state out of pymunk's batch table of every body: ``out[i]`` is row
    ``rows[i]`` at ``columns`` (x, y, angle, vx, vy, angular rate), the angle wrapped to
    (-pi, pi]. One call instead of a fancy index, a copy and a wrap of arrays of a few rows."""
    for i in range(rows.shape[0]):
        row = rows[i]
        for c in range(6):
            out[i, c] = table[row, columns[c]]
        out[i, 2] = math.pi - (math.pi - out[i, 2]) % (2.0 * math.pi)


@entry("void(f8[::1], f8[::1], f8, f8, f8[::1], f8[:, ::1], f8[:, ::1])")
def wheel_setpoints(left, right, limit, dead_band, scale, gain, out):
    """The wheel setpoints [RPM] the firmware takes from commands ``left``, ``right``: each
    clipped to the motor's ``limit``, zero inside its ``dead_band``, then times the robot's
    battery ``scale`` and its wheels' ``gain`` (N, 2)."""
    for i in range(left.shape[0]):
        for side in range(2):
            wanted = left[i] if side == 0 else right[i]
            if abs(wanted) < dead_band:
                out[i, side] = 0.0
            else:
                out[i, side] = scale[i] * gain[i, side] * min(max(wanted, -limit), limit)
