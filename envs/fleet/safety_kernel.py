"""The fleet step's safety filters (:mod:`envs.fleet.step_kernel`), compiled: the circle rules
on the monitor's own geometry (:func:`stack.safety.circle_kernel.circles_and_lanes`) with
its rules' table of who stops, and the barrier certificates by the barrier filter's kernel
itself (:func:`stack.safety.barrier_kernel.barrier_commands`) on the table's obstacle map.
"""

from __future__ import annotations

import math

import numpy as np

from envs.fleet.params import (
    P_BARRIER_RADIUS,
    P_BASE,
    P_BENT,
    P_DELAY,
    P_DISTANCE,
    P_FRONT,
    P_GAMMA,
    P_LANE_REACH,
    P_MEET,
    P_MIN_GAP,
    P_OFFSET,
    P_PART,
    P_REACH,
    P_REAR,
    P_WHEEL_SPEED,
)
from stack.compiled import inner
from stack.safety.barrier_kernel import barrier_commands_read
from stack.safety.circle_kernel import circles_and_lanes


@inner
def circle_rules(r0, n, poses, v, w, active, last_v, engaged, side_latched, exempt, params):
    """The circle rules' holds on the table's (v, w), as the collision monitor decides them
    (:class:`stack.safety.monitor.CollisionMonitor`; no operator and no planner here, so no
    overrides, replans or yields): front circles meeting stop the later robot, a follower
    stops, a side approach stops both for good, and a robot with another in its lane closer
    than the gap may only turn or back off."""
    seen = np.ones(n, np.bool_)
    drift = np.zeros(n)
    sign = np.empty(n)
    for a in range(n):
        sign[a] = -1.0 if last_v[r0 + a] < 0.0 else 1.0
    pairs, lane = circles_and_lanes(
        poses[r0 : r0 + n],
        seen,
        drift,
        sign,
        engaged,
        side_latched,
        exempt,
        params[P_FRONT],
        params[P_REAR],
        params[P_MEET],
        params[P_PART],
        params[P_LANE_REACH],
        params[P_MIN_GAP],
    )
    stop = np.zeros(n, np.bool_)
    held = np.zeros(n, np.bool_)
    for k in range(pairs.shape[0]):
        i = pairs[k, 0]
        j = pairs[k, 1]
        if not (active[r0 + i] or active[r0 + j]):
            continue
        e = engaged[i, j]
        ff, fr, rf, rr = e[0, 0], e[0, 1], e[1, 0], e[1, 1]
        if (ff and fr) or (rf and rr) or (ff and rf) or (fr and rr):
            side_latched[i, j] = True
        if side_latched[i, j]:
            stop[i] = stop[j] = True
        elif ff and not (fr or rf or rr):
            stop[max(i, j)] = True  # the higher id (index) stops
        elif fr:
            stop[i] = True
        elif rf:
            stop[j] = True
    for k in range(lane.shape[0]):
        held[lane[k, 0]] = True
    for a in range(n):
        r = r0 + a
        if not active[r]:
            continue
        if stop[a]:
            v[r] = 0.0
            w[r] = 0.0
        elif held[a]:
            v[r] = min(v[r], 0.0)


@inner
def barriers(r0, n, poses, headings, v, w, active, q_last, readings, params, v_out, w_out, relaxed):
    """The barrier filter's conditions on the table's (v, w), as
    :class:`stack.safety.barriers.BarrierFilter` sets them up on true poses (no deadlock
    breaker: an environment's policy is the one to get out of a jam). ``headings`` (R, 2): each
    robot's heading's cosine and sine; ``readings``: the table's map at each of its robots
    (:func:`stack.safety.barrier_kernel.map_readings`)."""
    r1 = r0 + n
    half_base, wheel_speed = 0.5 * params[P_BASE], params[P_WHEEL_SPEED]
    filtered = np.empty(n, np.bool_)
    margin = np.empty(n)
    for a in range(n):
        r = r0 + a
        load = (abs(v[r]) + abs(w[r]) * half_base) / wheel_speed
        if load > 1.0:  # within the wheels, keeping the curvature
            v[r] /= load
            w[r] /= load
        filtered[a] = active[r] and abs(v[r]) + abs(w[r]) > 0.0
        margin[a] = math.sqrt(q_last[r, 0] ** 2 + q_last[r, 1] ** 2) * params[P_DELAY]  # no hypot: slow
    settings = (
        params[P_OFFSET],
        params[P_DISTANCE],
        params[P_REACH],
        params[P_GAMMA],
        wheel_speed,
        half_base,
        params[P_BARRIER_RADIUS],
        params[P_BENT],
    )
    for coordinated in (True, False):
        barrier_commands_read(
            poses[r0:r1],
            headings[r0:r1],
            v[r0:r1],
            w[r0:r1],
            filtered,
            margin,
            settings,
            readings,
            q_last[r0:r1],
            coordinated,
            v_out[r0:r1],
            w_out[r0:r1],
            relaxed[r0:r1],
        )
        if not relaxed[r0:r1].any():
            break
    offset = params[P_OFFSET]
    for r in range(r0, r1):
        c, s = headings[r, 0], headings[r, 1]
        v[r], w[r] = v_out[r], w_out[r]
        q_last[r, 0] = c * v[r] - offset * s * w[r]
        q_last[r, 1] = s * v[r] + offset * c * w[r]
