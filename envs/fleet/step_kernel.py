"""One step of every table at once, compiled (numba): actions, the safety filter, the wheels'
lag and kinematics, contacts, the range scan, rewards and observations.

Per table, in one call for them all:

1. the actions become (v, w) as MultiNavigate's do (fractions of the top speed and turn
   rate, or of the wheels' top speed); a robot that is not ``active`` is sent (0, 0);
2. the safety filter bends them: the circle rules (:func:`stack.safety.circle_kernel.
   circles_and_lanes`, the monitor's own geometry, with its rules' table of who stops) and
   or the barrier certificates (:func:`stack.safety.barrier_kernel.barrier_commands`, the
   barrier filter's kernel itself, on the table's obstacle map);
3. the wheel speeds (scaled together within the limit), the firmware's setpoints (clipped,
   dead band), then ``substeps`` physics steps as the twin takes them
   (:mod:`twin.physics`): the motors' first-order lag, the control body's velocity at the
   heading half a step on, positions moved by the body's velocity of the step before (a
   free robot's track is the twin's to rounding), then contacts;
4. contacts between the robots' rounded squares, the walls and the obstacles' convex
   pieces (:mod:`envs.fleet.geometry_kernel`), counted when they begin (a pair apart for
   more than ``PERSISTENCE`` steps begins anew, as pymunk's arbiters do), and resolved as the
   twin's bodies meet at these speeds: a robot loses its velocity into a wall or an obstacle,
   two robots pressed together share their velocity along the normal (equal masses, equal
   traction: the pymunk pair moves at the mean), and an overlap past the collision slop is
   pushed apart. No contact torque: a robot's heading follows its wheels;
5. the range scan (:mod:`envs.fleet.scan_kernel`: MultiNavigate's rays, on the obstacles'
   outlines), rewards, and the observation (:func:`envs.observation._observe`).
"""

from __future__ import annotations

import math

import numpy as np

from envs.fleet.geometry_kernel import (
    WALL_NORMALS,
    polygon_distance,
    square_circle_distance,
    square_corners,
    wall_distances,
)
from envs.fleet.scan_kernel import scan_table
from envs.observation import _observe
from stack.compiled import entry, inner
from stack.safety.barrier_kernel import barrier_commands
from stack.safety.circle_kernel import circles_and_lanes

PERSISTENCE = 3
"""Physics steps two shapes may be apart and still count as one contact (pymunk's
``collision_persistence``)."""
NEVER = -(10**9)
"""A contact's last step where it never happened."""

# params: the float settings, by index
P_DT, P_MAX_V, P_MAX_W, P_MAX_RPM, P_RADIUS, P_BASE, P_LAG, P_GRIP, P_DEAD = 0, 1, 2, 3, 4, 5, 6, 7, 8
P_HALF, P_ROUND, P_SLOP, P_WIDTH, P_HEIGHT, P_TOL, P_RAY_RANGE, P_RAY_RADIUS = 9, 10, 11, 12, 13, 14, 15, 16
P_RES, P_OFFSET, P_DISTANCE, P_REACH, P_GAMMA, P_WHEEL_SPEED, P_BARRIER_RADIUS = 17, 18, 19, 20, 21, 22, 23
P_BENT, P_DELAY, P_DIAGONAL, P_FRONT, P_REAR, P_MEET, P_PART, P_LANE_REACH, P_MIN_GAP = (
    24,
    25,
    26,
    27,
    28,
    29,
    30,
    31,
    32,
)
N_PARAMS = 33
# flags: the integer settings, by index
F_WHEELS, F_BARRIERS, F_RULES, F_SUBSTEPS, F_END_ON_CONTACT = 0, 1, 2, 3, 4
N_FLAGS = 5


@inner
def _resolve_static(state, vel, i, distance, nx, ny, slop):
    """Robot i against something that does not move: its velocity into it goes, and an
    overlap past the slop is pushed out."""
    into = vel[i, 0] * nx + vel[i, 1] * ny
    if into > 0.0:
        vel[i, 0] -= into * nx
        vel[i, 1] -= into * ny
    if -distance > slop:
        push = -distance - slop
        state[i, 0] -= push * nx
        state[i, 1] -= push * ny


@inner
def _nearby(r0, n, poses, circles, n_circles, bounds, n_polys, params, margin, near, pairs):
    """Before a step's physics: which of the table's robots may touch a wall or an obstacle
    within ``margin`` [m] of travel (``near``), and the pairs of robots that may touch each
    other (into ``pairs``; their count is returned). The physics steps check only those."""
    half, rounding = params[P_HALF], params[P_ROUND]
    body = half * math.sqrt(2.0) + rounding  # the rounded square's circumscribed circle
    width, height = params[P_WIDTH], params[P_HEIGHT]
    for a in range(n):
        i = r0 + a
        x, y = poses[i, 0], poses[i, 1]
        close = min(x, y, width - x, height - y) < body + margin
        for k in range(n_circles):
            if math.hypot(circles[k, 0] - x, circles[k, 1] - y) < circles[k, 2] + body + margin:
                close = True
        for k in range(n_polys):
            if math.hypot(bounds[k, 0] - x, bounds[k, 1] - y) < bounds[k, 2] + body + margin:
                close = True
        near[a] = close
    count = 0
    reach = 2.0 * (body + margin)
    for a in range(n):
        i = r0 + a
        for b in range(a + 1, n):
            j = r0 + b
            dx, dy = poses[j, 0] - poses[i, 0], poses[j, 1] - poses[i, 1]
            if dx * dx + dy * dy < reach * reach:
                pairs[count, 0], pairs[count, 1] = a, b
                count += 1
    return count


@inner
def _contacts(
    r0,
    n,
    poses,
    vel,
    circles,
    n_circles,
    polys,
    n_verts,
    n_polys,
    bounds,
    near,
    pairs,
    n_pairs,
    touch_robot,
    touch_wall,
    touch_circle,
    touch_poly,
    tick,
    params,
    new_contacts,
    corners,
    other,
    walls,
):
    """Contacts of the table whose robots are ``r0 : r0 + n`` after a physics step, of the
    robots and pairs :func:`_nearby` found: counted where they begin, and resolved."""
    half, rounding, slop = params[P_HALF], params[P_ROUND], params[P_SLOP]
    width, height = params[P_WIDTH], params[P_HEIGHT]
    reach = 2.0 * (half * math.sqrt(2.0) + rounding)
    for a in range(n):
        if not near[a]:
            continue
        i = r0 + a
        x, y, heading = poses[i, 0], poses[i, 1], poses[i, 2]
        square_corners(x, y, heading, half, corners)
        wall_distances(corners, width, height, walls)
        for k in range(4):
            d = walls[k] - rounding
            if d < 0.0:
                if tick - touch_wall[i, k] > PERSISTENCE:
                    new_contacts[i] += 1
                touch_wall[i, k] = tick
                _resolve_static(poses, vel, i, d, WALL_NORMALS[k, 0], WALL_NORMALS[k, 1], slop)
        for k in range(n_circles):
            cx, cy, radius = circles[k, 0], circles[k, 1], circles[k, 2]
            if math.hypot(cx - poses[i, 0], cy - poses[i, 1]) > radius + reach:
                continue
            d, nx, ny = square_circle_distance(poses[i, 0], poses[i, 1], heading, half, cx, cy, radius)
            d -= rounding
            if d < 0.0:
                if tick - touch_circle[i, k] > PERSISTENCE:
                    new_contacts[i] += 1
                touch_circle[i, k] = tick
                _resolve_static(poses, vel, i, d, nx, ny, slop)
        for k in range(n_polys):
            if (
                math.hypot(bounds[k, 0] - poses[i, 0], bounds[k, 1] - poses[i, 1])
                > bounds[k, 2] + 0.5 * reach
            ):
                continue
            square_corners(poses[i, 0], poses[i, 1], heading, half, corners)
            d, nx, ny = polygon_distance(corners, 4, polys[k], n_verts[k])
            d -= rounding
            if d < 0.0:
                if tick - touch_poly[i, k] > PERSISTENCE:
                    new_contacts[i] += 1
                touch_poly[i, k] = tick
                _resolve_static(poses, vel, i, d, nx, ny, slop)
    for p in range(n_pairs):
        a, b = pairs[p, 0], pairs[p, 1]
        i, j = r0 + a, r0 + b
        if math.hypot(poses[j, 0] - poses[i, 0], poses[j, 1] - poses[i, 1]) > reach:
            continue
        square_corners(poses[i, 0], poses[i, 1], poses[i, 2], half, corners)
        square_corners(poses[j, 0], poses[j, 1], poses[j, 2], half, other)
        d, nx, ny = polygon_distance(corners, 4, other, 4)
        d -= 2.0 * rounding
        if d >= 0.0:
            continue
        if tick - touch_robot[i, b] > PERSISTENCE:
            new_contacts[i] += 1
            new_contacts[j] += 1
        touch_robot[i, b] = tick
        vi = vel[i, 0] * nx + vel[i, 1] * ny
        vj = vel[j, 0] * nx + vel[j, 1] * ny
        if vi > vj:  # closing: the pair moves at the mean along the normal
            mean = 0.5 * (vi + vj)
            vel[i, 0] += (mean - vi) * nx
            vel[i, 1] += (mean - vi) * ny
            vel[j, 0] += (mean - vj) * nx
            vel[j, 1] += (mean - vj) * ny
        if -d > slop:
            push = 0.5 * (-d - slop)
            poses[i, 0] -= push * nx
            poses[i, 1] -= push * ny
            poses[j, 0] += push * nx
            poses[j, 1] += push * ny


@inner
def _circle_rules(r0, n, poses, v, w, active, last_v, engaged, side_latched, exempt, params):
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
def _barriers(r0, n, poses, v, w, active, q_last, clearance, params, v_out, w_out, relaxed):
    """The barrier filter's conditions on the table's (v, w), as
    :class:`stack.safety.barriers.BarrierFilter` sets them up on true poses (no deadlock
    breaker: an environment's policy is the one to get out of a jam)."""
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
        margin[a] = math.hypot(q_last[r, 0], q_last[r, 1]) * params[P_DELAY]
    for coordinated in (True, False):
        barrier_commands(
            poses[r0:r1],
            v[r0:r1],
            w[r0:r1],
            filtered,
            params[P_OFFSET],
            params[P_DISTANCE],
            margin,
            params[P_REACH],
            params[P_GAMMA],
            wheel_speed,
            half_base,
            clearance,
            params[P_RES],
            params[P_BARRIER_RADIUS],
            params[P_BENT],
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
        c, s = math.cos(poses[r, 2]), math.sin(poses[r, 2])
        v[r], w[r] = v_out[r], w_out[r]
        q_last[r, 0] = c * v[r] - offset * s * w[r]
        q_last[r, 1] = s * v[r] + offset * c * w[r]


@inner
def _wheel_targets(r, v, w, params, targets):
    """(v, w) -> the firmware's setpoints [RPM]: both wheels scaled within the limit (the
    curvature kept), clipped, zero inside the dead band."""
    scale = 60.0 / (2.0 * math.pi) / (2.0 * params[P_RADIUS])
    right = (2.0 * v + w * params[P_BASE]) * scale
    left = (2.0 * v - w * params[P_BASE]) * scale
    limit = params[P_MAX_RPM]
    peak = max(abs(left), abs(right))
    if peak > limit:
        left *= limit / peak
        right *= limit / peak
    for side, wanted in ((0, left), (1, right)):
        targets[r, side] = 0.0 if abs(wanted) < params[P_DEAD] else min(max(wanted, -limit), limit)


@entry(
    "void(f8[:, ::1], f8[:, ::1], f8[:, ::1], f8[:, ::1], f8[:, ::1], b1[::1], f8[:, ::1], f8[::1], "
    "f8[:, ::1], f8[::1], f8[:, :, ::1], i8[::1], f8[:, :, :, ::1], i8[:, ::1], i8[::1], f8[:, :, ::1], "
    "f4[:, :, ::1], "
    "i8[:, ::1], i8[:, ::1], i8[:, ::1], i8[:, ::1], b1[:, :, :, ::1], b1[:, ::1], b1[:, ::1], i8, "
    "f8[::1], i8[::1], f8[::1], f8[::1], f8[::1], i8[::1], b1[::1], f8[:, ::1], f4[:, ::1])"
)
def step_tables(
    poses,
    vel,
    wheels,
    targets,
    actions,
    active,
    goals,
    distance,
    q_last,
    last_v,
    circles,
    n_circles,
    polys,
    n_verts,
    n_polys,
    bounds,
    clearances,
    touch_robot,
    touch_wall,
    touch_circle,
    touch_poly,
    engaged,
    side_latched,
    exempt,
    tick,
    params,
    flags,
    angles,
    time_left,
    rewards,
    new_contacts,
    reached,
    ranges,
    obs,
):
    """Every table one environment step on; ``R = T N`` robots, table t's ``t N : (t + 1) N``.

    State, updated: ``poses`` (R, 3) x, y, heading; ``vel`` (R, 3) the bodies' vx, vy, w;
    ``wheels`` and ``targets`` (R, 2) wheel speeds and setpoints [RPM]; ``distance`` (R,)
    to the goal; ``q_last`` (R, 2) and ``last_v`` (R,) the filters' memory; the contacts'
    last steps (``touch_*``) and the circle rules' flags (``engaged`` (R, N, 2, 2),
    ``side_latched``, ``exempt`` (R, N)). Per table: ``circles`` (T, C, 3), ``polys``
    (T, P, V, 2) with ``n_verts`` (T, P) and their bounding circles ``bounds`` (T, P, 3),
    and ``clearances`` (T, H, W) (the barriers' map). ``tick``: the physics steps taken so
    far. Out: ``rewards``, ``new_contacts``, ``reached``, ``ranges`` and ``obs`` of every
    robot."""
    total = poses.shape[0]
    n = touch_robot.shape[1]
    tables = total // n
    dt = params[P_DT]
    substeps = flags[F_SUBSTEPS]
    v = np.empty(total)
    w = np.empty(total)
    v_out = np.empty(total)
    w_out = np.empty(total)
    relaxed = np.zeros(total, np.bool_)
    corners = np.empty((4, 2))
    other = np.empty((4, 2))
    near = np.empty(n, np.bool_)
    pairs = np.empty((n * (n - 1) // 2, 2), np.int64)
    margin = 2.0 * params[P_MAX_V] * dt * substeps + params[P_SLOP]  # as far as a step may carry it
    walls = np.empty(4)
    r_rpm = 2.0 * math.pi / 60.0 * params[P_RADIUS] * params[P_GRIP]
    for r in range(total):
        a0 = min(max(actions[r, 0], -1.0), 1.0) if active[r] else 0.0
        a1 = min(max(actions[r, 1], -1.0), 1.0) if active[r] else 0.0
        if flags[F_WHEELS]:
            left, right = a0 * params[P_MAX_RPM], a1 * params[P_MAX_RPM]
            v[r] = 0.5 * (left + right) * 2.0 * math.pi / 60.0 * params[P_RADIUS]
            w[r] = (right - left) * 2.0 * math.pi / 60.0 * params[P_RADIUS] / params[P_BASE]
        else:
            v[r], w[r] = a0 * params[P_MAX_V], a1 * params[P_MAX_W]
        new_contacts[r] = 0
    for t in range(tables):
        r0 = t * n
        if flags[F_RULES]:
            _circle_rules(
                r0,
                n,
                poses,
                v,
                w,
                active,
                last_v,
                engaged[r0 : r0 + n],
                side_latched[r0 : r0 + n],
                exempt[r0 : r0 + n],
                params,
            )
        if flags[F_BARRIERS]:
            _barriers(r0, n, poses, v, w, active, q_last, clearances[t], params, v_out, w_out, relaxed)
        for r in range(r0, r0 + n):
            last_v[r] = v[r]
            _wheel_targets(r, v[r], w[r], params, targets)
        n_pairs = _nearby(
            r0, n, poses, circles[t], n_circles[t], bounds[t], n_polys[t], params, margin, near, pairs
        )
        for k in range(substeps):
            for r in range(r0, r0 + n):
                for side in range(2):
                    wheels[r, side] += params[P_LAG] * (targets[r, side] - wheels[r, side])
                forward = 0.5 * (wheels[r, 0] + wheels[r, 1]) * r_rpm
                turn = (wheels[r, 1] - wheels[r, 0]) * r_rpm / params[P_BASE]
                middle = poses[r, 2] + 0.5 * turn * dt
                poses[r, 0] += vel[r, 0] * dt
                poses[r, 1] += vel[r, 1] * dt
                poses[r, 2] += vel[r, 2] * dt
                vel[r, 0] = forward * math.cos(middle)
                vel[r, 1] = forward * math.sin(middle)
                vel[r, 2] = turn
            _contacts(
                r0,
                n,
                poses,
                vel,
                circles[t],
                n_circles[t],
                polys[t],
                n_verts[t],
                n_polys[t],
                bounds[t],
                near,
                pairs,
                n_pairs,
                touch_robot,
                touch_wall,
                touch_circle,
                touch_poly,
                tick + k,
                params,
                new_contacts,
                corners,
                other,
                walls,
            )
        for r in range(r0, r0 + n):
            poses[r, 2] = math.pi - (math.pi - poses[r, 2]) % (2.0 * math.pi)
        scan_table(
            r0,
            n,
            poses,
            angles,
            circles[t],
            n_circles[t],
            polys[t],
            n_verts[t],
            n_polys[t],
            bounds[t],
            params[P_WIDTH],
            params[P_HEIGHT],
            params[P_RAY_RANGE],
            params[P_RAY_RADIUS],
            ranges,
        )
    step_s = dt * substeps
    for r in range(total):
        d = math.hypot(poses[r, 0] - goals[r, 0], poses[r, 1] - goals[r, 1])
        reached[r] = d <= params[P_TOL]
        rewards[r] = 10.0 * (distance[r] - d) - step_s - 5.0 * new_contacts[r] + 10.0 * reached[r]
        distance[r] = d
    _observe(
        poses,
        vel,
        goals,
        ranges,
        params[P_MAX_V],
        params[P_MAX_W],
        params[P_DIAGONAL],
        time_left,
        params[P_RAY_RANGE],
        obs,
    )
