"""One step of every table at once, compiled (numba): actions, the safety filter, the wheels'
lag and kinematics, contacts, the range scan, rewards and observations.

Per table, in one call for them all:

1. the actions become (v, w) as MultiNavigate's do (fractions of the top speed and turn
   rate, or of the wheels' top speed); a robot that is not ``active`` is sent (0, 0);
2. the safety filter bends them (:mod:`envs.fleet.safety_kernel`): the circle rules (the
   monitor's own geometry, with its rules' table of who stops) and or the barrier
   certificates (the barrier filter's kernel itself, on the table's obstacle map);
3. the wheel speeds (scaled together within the limit), the firmware's setpoints (clipped,
   dead band), then ``substeps`` physics steps as the twin takes them
   (:mod:`twin.physics`): the motors' first-order lag, the control body's velocity at the
   heading half a step on, positions moved by the body's velocity of the step before (a
   free robot's track is the twin's to rounding), then contacts;
4. contacts between the robots, the walls and the obstacles, counted where they begin and
   resolved as the twin's bodies meet at these speeds (:mod:`envs.fleet.contact_kernel`);
5. the range scan (:mod:`envs.fleet.scan_kernel`: MultiNavigate's rays, on the obstacles'
   outlines), rewards, and the observation (:func:`envs.observation.observe_row`).
"""

from __future__ import annotations

import math

import numpy as np

from envs.fleet.contact_kernel import contacts, nearby
from envs.fleet.map_prefetch import prefetch_maps
from envs.fleet.params import (
    F_BARRIERS,
    F_RULES,
    F_SUBSTEPS,
    F_WHEELS,
    P_BASE,
    P_DEAD,
    P_DIAGONAL,
    P_DT,
    P_GRIP,
    P_HEIGHT,
    P_LAG,
    P_MAX_RPM,
    P_MAX_V,
    P_MAX_W,
    P_RADIUS,
    P_RAY_RADIUS,
    P_RAY_RANGE,
    P_RES,
    P_SLOP,
    P_TOL,
    P_WIDTH,
)
from envs.fleet.safety_kernel import barriers, circle_rules
from envs.fleet.scan_kernel import headings_of, ray_directions, scan_fleet
from envs.observation import observe_row
from stack.compiled import entry, inner
from stack.safety.barrier_kernel import map_readings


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
    "void(f8[:, ::1], f8[:, ::1], f8[:, ::1], f8[:, ::1], f8[:, ::1], f8[:, ::1], b1[::1], f8[:, ::1], "
    "f8[::1], f8[:, ::1], f8[::1], f8[:, :, ::1], i8[::1], f8[:, :, :, ::1], i8[:, ::1], i8[::1], "
    "f8[:, :, ::1], f4[:, :, ::1], "
    "i8[:, ::1], i8[:, ::1], i8[:, ::1], i8[:, ::1], b1[:, :, :, ::1], b1[:, ::1], b1[:, ::1], i8, "
    "f8[::1], i8[::1], f8[::1], f8[::1], f8[::1], i8[::1], b1[::1], f8[:, ::1], f4[:, ::1])"
)
def step_tables(
    poses,
    headings,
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

    State, updated: ``poses`` (R, 3) x, y, heading; ``headings`` (R, 2) the headings' cosines
    and sines (the barriers' at the start, the scan's and the observation's after the
    physics, kept for the next step); ``vel`` (R, 3) the bodies' vx, vy, w;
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
    readings = np.empty((total if flags[F_BARRIERS] and clearances.shape[1] > 1 else 0, 3))
    if readings.shape[0]:
        prefetch_maps(clearances[0], params[P_RES], poses, 0, n)
    for t in range(tables):
        r0 = t * n
        if readings.shape[0]:  # the table's map at each robot, the next table's asked for meanwhile
            if t + 1 < tables:
                prefetch_maps(clearances[t + 1], params[P_RES], poses, r0 + n, r0 + 2 * n)
            map_readings(clearances[t], params[P_RES], poses[r0 : r0 + n], readings[r0 : r0 + n])
        # the table's obstacles, taken once (each view of an array is counted in and out)
        table_circles, table_polys, table_verts, table_bounds = circles[t], polys[t], n_verts[t], bounds[t]
        if flags[F_RULES]:
            circle_rules(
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
            barriers(
                r0,
                n,
                poses,
                headings,
                v,
                w,
                active,
                q_last,
                readings[r0 : r0 + n],
                params,
                v_out,
                w_out,
                relaxed,
            )
        for r in range(r0, r0 + n):
            last_v[r] = v[r]
            _wheel_targets(r, v[r], w[r], params, targets)
        n_near, n_pairs = nearby(
            r0, n, poses, table_circles, n_circles[t], table_bounds, n_polys[t], params, margin, near, pairs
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
            if n_near == 0 and n_pairs == 0:
                continue  # no robot of the table may touch anything this step
            contacts(
                r0,
                n,
                poses,
                vel,
                table_circles,
                n_circles[t],
                table_polys,
                table_verts,
                n_polys[t],
                table_bounds,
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
    for r in range(total):
        if not -math.pi < poses[r, 2] <= math.pi:  # a heading within the half-turns stays as it is
            poses[r, 2] = math.pi - (math.pi - poses[r, 2]) % (2.0 * math.pi)
    headings_of(poses, 0, total, headings)
    scan_fleet(
        poses,
        headings,
        ray_directions(angles),
        circles,
        n_circles,
        polys,
        n_verts,
        n_polys,
        bounds,
        params[P_WIDTH],
        params[P_HEIGHT],
        params[P_RAY_RANGE],
        params[P_RAY_RADIUS],
        ranges,
    )
    step_s = dt * substeps
    for r in range(total):
        d = math.sqrt((poses[r, 0] - goals[r, 0]) ** 2 + (poses[r, 1] - goals[r, 1]) ** 2)
        reached[r] = d <= params[P_TOL]
        rewards[r] = 10.0 * (distance[r] - d) - step_s - 5.0 * new_contacts[r] + 10.0 * reached[r]
        distance[r] = d
    for r in range(total):
        observe_row(
            r, headings[r, 0], headings[r, 1],
            poses, vel, goals, ranges, params[P_MAX_V], params[P_MAX_W], params[P_DIAGONAL], time_left,
            params[P_RAY_RANGE], obs,
        )  # fmt: skip
