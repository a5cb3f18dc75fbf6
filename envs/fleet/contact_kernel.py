"""Contacts of the fleet step (:mod:`envs.fleet.step_kernel`), compiled: between the robots'
rounded squares, the walls and the obstacles' convex pieces (:mod:`envs.fleet.geometry_kernel`),
counted when they begin (a pair apart for more than :data:`PERSISTENCE` steps begins anew, as
pymunk's arbiters do), and resolved as the twin's bodies meet at these speeds: a robot loses
its velocity into a wall or an obstacle, two robots pressed together share their velocity
along the normal (equal masses, equal traction: the pymunk pair moves at the mean), and an
overlap past the collision slop is pushed apart. No contact torque: a robot's heading
follows its wheels.
"""

from __future__ import annotations

import math

from envs.fleet.geometry_kernel import (
    WALL_NORMALS,
    polygon_distance,
    square_circle_distance,
    square_corners,
    wall_distances,
)
from envs.fleet.params import P_HALF, P_HEIGHT, P_ROUND, P_SLOP, P_WIDTH
from stack.compiled import inner

PERSISTENCE = 3
"""Physics steps two shapes may be apart and still count as one contact (pymunk's
``collision_persistence``)."""
NEVER = -(10**9)
"""A contact's last step where it never happened."""


@inner
def _within(dx, dy, reach):
    """Whether (dx, dy) is within ``reach`` (no root: these are the cheap tests before the
    shapes' own)."""
    return dx * dx + dy * dy <= reach * reach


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
def _touch_static(touch, i, k, tick, new_contacts, poses, vel, distance, nx, ny, slop):
    """Robot i touching the wall or obstacle ``k`` (``distance`` < 0): a contact counted where
    it begins (apart for more than :data:`PERSISTENCE` steps before), then resolved."""
    if tick - touch[i, k] > PERSISTENCE:
        new_contacts[i] += 1
    touch[i, k] = tick
    _resolve_static(poses, vel, i, distance, nx, ny, slop)


@inner
def nearby(r0, n, poses, circles, n_circles, bounds, n_polys, params, margin, near, pairs):
    """Before a step's physics: which of the table's robots may touch a wall or an obstacle
    within ``margin`` [m] of travel (``near``), and the pairs of robots that may touch each
    other (into ``pairs``). Returns how many robots are near and how many pairs: the physics
    steps check only those (and a table with none, none at all)."""
    half, rounding = params[P_HALF], params[P_ROUND]
    body = half * math.sqrt(2.0) + rounding  # the rounded square's circumscribed circle
    width, height = params[P_WIDTH], params[P_HEIGHT]
    for a in range(n):
        i = r0 + a
        x, y = poses[i, 0], poses[i, 1]
        close = min(x, y, width - x, height - y) < body + margin
        for k in range(n_circles):
            if _within(circles[k, 0] - x, circles[k, 1] - y, circles[k, 2] + body + margin):
                close = True
        for k in range(n_polys):
            if _within(bounds[k, 0] - x, bounds[k, 1] - y, bounds[k, 2] + body + margin):
                close = True
        near[a] = close
    n_near = 0
    for a in range(n):
        n_near += near[a]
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
    return n_near, count


@inner
def contacts(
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
    robots and pairs :func:`nearby` found: counted where they begin, and resolved."""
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
                normal_x, normal_y = WALL_NORMALS[k, 0], WALL_NORMALS[k, 1]
                _touch_static(touch_wall, i, k, tick, new_contacts, poses, vel, d, normal_x, normal_y, slop)
        for k in range(n_circles):
            cx, cy, radius = circles[k, 0], circles[k, 1], circles[k, 2]
            if not _within(cx - poses[i, 0], cy - poses[i, 1], radius + reach):
                continue
            d, nx, ny = square_circle_distance(poses[i, 0], poses[i, 1], heading, half, cx, cy, radius)
            d -= rounding
            if d < 0.0:
                _touch_static(touch_circle, i, k, tick, new_contacts, poses, vel, d, nx, ny, slop)
        for k in range(n_polys):
            if not _within(
                bounds[k, 0] - poses[i, 0], bounds[k, 1] - poses[i, 1], bounds[k, 2] + 0.5 * reach
            ):
                continue
            square_corners(poses[i, 0], poses[i, 1], heading, half, corners)
            d, nx, ny = polygon_distance(corners, 4, polys[k], n_verts[k])
            d -= rounding
            if d < 0.0:
                _touch_static(touch_poly, i, k, tick, new_contacts, poses, vel, d, nx, ny, slop)
    for p in range(n_pairs):
        a, b = pairs[p, 0], pairs[p, 1]
        i, j = r0 + a, r0 + b
        if not _within(poses[j, 0] - poses[i, 0], poses[j, 1] - poses[i, 1], reach):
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
