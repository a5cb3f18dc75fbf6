"""Barrier certificates for unicycles, compiled (numba): each robot's (v, w) changed as little as
keeps it apart from the others, from the obstacles and within its wheels' limits.

Each robot steers a point ``offset`` ahead of its axle, whose velocity ``q`` is any
vector of the plane (``q = J(phi) (v, w)``, J invertible for an offset above zero).
In that plane every condition is a half-plane, so each robot's problem is the point
of a convex polygon nearest its wished ``q``: a two-variable quadratic program,
solved exactly by taking its edges in turn (a few dozen at most, Seidel's way:
:func:`stack.safety.polygon_qp.nearest_in_polygon`) instead of one solver call over
the whole fleet. The conditions, for robot i:

- another robot j within ``reach``: h = |p_i - p_j|^2 - D^2, its rate
  2 (p_i - p_j) . (q_i - q_j) kept at least -gamma h. Robots choose one after
  another: j's velocity is the one it chose this step, or, for a robot still to
  choose, last step's (that one, choosing later, keeps the condition exactly,
  knowing where i goes); zero for a robot that stands. Knowing each other's
  velocities, neighbours may drive side by side, and a crowd may circle;
- the obstacles and the table's edge, from the map's clearance at the robot's
  centre (which moves along its heading at v): h = clearance - radius, less the
  part of the margin its last velocity carried it towards them;
- the wheels: |v| + |w| b / 2 at most the wheels' top speed;
- the speed of a bent command: its steered point no faster than the wish, or than
  ``bent_speed`` where the wish is slower (within the octagon round that circle, at most
  8 % past it). The nearest safe point to a wish may lie far out on an edge of the polygon:
  a robot asked to creep, and pushed back and then forth by a crowd, was sent 4 times its
  cruise speed, further than its margin for the delay (the motors' lag) allowed.

``coordinated=False`` is the fallback for a step on which a robot is cornered
(its polygon empty): each robot keeps half of every pair's condition as if the
other stood, which zero always satisfies while h >= 0, and the two halves make
the whole whatever the other does. Where even that is empty (a robot already
inside another's distance, after a delay or a push) its pair conditions are
relaxed to "move apart no faster than the cap", or if that is empty too, to "come
no closer", and its flag says so.
"""

from __future__ import annotations

import math

import numpy as np

from stack.compiled import entry, inner
from stack.safety.polygon_qp import EPS, feasible, nearest_in_polygon

ONE_CELL = 32
"""Up to this many robots, each robot's neighbours are looked for among them all, not by cells."""
OCTAGON = np.array([(math.cos(k * math.pi / 4), math.sin(k * math.pi / 4)) for k in range(8)])
"""The speed's octagon's outward normals (a constant of the compiled kernels)."""


@entry("UniTuple(f8, 3)(f4[:, ::1], f8, f8, f8)")
def clearance_and_gradient(grid, res, x, y):
    """The map's clearance at (x, y), bilinear between cell centres, and its gradient."""
    return _clearance_and_gradient(grid, res, x, y)


@inner
def map_readings(grid, res, poses, out):
    """The map's clearance and its gradient at each pose's centre, into ``out`` (N, 3); nothing
    where the map is none (one cell). Read in one loop of their own, before the robots' problems:
    a map is too big to stay cached between steps, and the reads of one loop go to the memory
    together instead of one after another (the fleet reads every table's robots at once)."""
    if grid.shape[0] > 1:
        for i in range(poses.shape[0]):
            out[i, 0], out[i, 1], out[i, 2] = _clearance_and_gradient(grid, res, poses[i, 0], poses[i, 1])


@inner
def _clearance_and_gradient(grid, res, x, y):
    rows, cols = grid.shape
    fx = x / res - 0.5
    fy = y / res - 0.5
    x0 = min(max(int(math.floor(fx)), 0), cols - 2)
    y0 = min(max(int(math.floor(fy)), 0), rows - 2)
    tx = min(max(fx - x0, 0.0), 1.0)
    ty = min(max(fy - y0, 0.0), 1.0)
    g00, g10 = grid[y0, x0], grid[y0, x0 + 1]
    g01, g11 = grid[y0 + 1, x0], grid[y0 + 1, x0 + 1]
    value = g00 * (1 - tx) * (1 - ty) + g10 * tx * (1 - ty) + g01 * (1 - tx) * ty + g11 * tx * ty
    gx = ((g10 - g00) * (1 - ty) + (g11 - g01) * ty) / res
    gy = ((g01 - g00) * (1 - tx) + (g11 - g10) * tx) / res
    return value, gx, gy


@inner
def _grid(px, py, reach):
    """The robots by cells ``reach`` wide (at most 256 a side): robot ``members[k]`` for k in
    ``start[cell]:start[cell + 1]``, with each robot's cell column and row. A robot's
    neighbours within ``reach`` are then in its cell and the eight round it."""
    n = px.shape[0]
    x0, y0 = px.min(), py.min()
    size = max(reach, (px.max() - x0) / 255.0, (py.max() - y0) / 255.0, 1e-9)
    columns = int((px.max() - x0) / size) + 1
    rows = int((py.max() - y0) / size) + 1
    cx = np.empty(n, np.int64)
    cy = np.empty(n, np.int64)
    start = np.zeros(columns * rows + 1, np.int64)
    for i in range(n):
        cx[i] = min(int((px[i] - x0) / size), columns - 1)
        cy[i] = min(int((py[i] - y0) / size), rows - 1)
        start[cy[i] * columns + cx[i] + 1] += 1
    for cell in range(columns * rows):
        start[cell + 1] += start[cell]
    filled = start[:-1].copy()
    members = np.empty(n, np.int64)
    for i in range(n):
        cell = cy[i] * columns + cx[i]
        members[filled[cell]] = i
        filled[cell] += 1
    return start, members, cx, cy, columns, rows


@inner
def _one_cell(n):
    """Every robot in one cell, in order (:func:`_grid`'s form): for a few robots, cheaper
    than sorting them into cells, and their neighbours within reach are among them all."""
    start = np.empty(2, np.int64)
    start[0], start[1] = 0, n
    return start, np.arange(n), np.zeros(n, np.int64), np.zeros(n, np.int64), 1, 1


@entry(
    "void(f8[:, ::1], f8[::1], f8[::1], b1[::1], f8, f8, f8[::1], f8, f8, f8, f8, f4[:, ::1], f8, f8, "
    "f8, f8[:, ::1], b1, f8[::1], f8[::1], b1[::1])"
)
def barrier_commands(
    poses,
    v_nom,
    w_nom,
    filtered,
    offset,
    distance,
    margin,
    reach,
    gamma,
    wheel_speed,
    half_base,
    clearance,
    resolution,
    radius,
    bent_speed,
    q_last,
    coordinated,
    v_out,
    w_out,
    relaxed,
):
    """Safe (v, w) into ``v_out``, ``w_out`` for every robot; ``relaxed[i]`` where robot i's
    conditions could not all hold. ``filtered``: the robots whose commands may be changed (the
    others, standing, keep theirs and are kept clear of); ``margin[i]`` [m] is added to the
    distance of every pair with i (how far it may have gone unseen: the delay times its speed)."""
    readings = np.empty((poses.shape[0] if clearance.shape[0] > 1 else 0, 3))
    map_readings(clearance, resolution, poses, readings)
    headings = np.empty((poses.shape[0], 2))
    for i in range(poses.shape[0]):
        headings[i, 0], headings[i, 1] = math.cos(poses[i, 2]), math.sin(poses[i, 2])
    settings = (offset, distance, reach, gamma, wheel_speed, half_base, radius, bent_speed)
    barrier_commands_read(
        poses,
        headings,
        v_nom,
        w_nom,
        filtered,
        margin,
        settings,
        readings,
        q_last,
        coordinated,
        v_out,
        w_out,
        relaxed,
    )


@inner
def barrier_commands_read(
    poses,
    headings,
    v_nom,
    w_nom,
    filtered,
    margin,
    settings,
    readings,
    q_last,
    coordinated,
    v_out,
    w_out,
    relaxed,
):
    """:func:`barrier_commands` with each robot's heading's cosine and sine given (``headings``
    (N, 2): a fleet keeps them from the step before) and the map read already (``readings``
    (N, 3): each robot's clearance and its gradient, :func:`map_readings`; no rows where
    there is no map). ``settings``: the filter's (offset, distance, reach, gamma,
    wheel_speed, half_base, radius, bent_speed), as :func:`barrier_commands` takes them."""
    offset, distance, reach, gamma, wheel_speed, half_base, radius, bent_speed = settings
    mapped = readings.shape[0] > 0
    n = poses.shape[0]
    px = np.empty(n)
    py = np.empty(n)
    for i in range(n):
        px[i] = poses[i, 0] + offset * headings[i, 0]
        py[i] = poses[i, 1] + offset * headings[i, 1]
    if n > ONE_CELL:
        start, members, cx, cy, columns, rows = _grid(px, py, reach)
    else:
        start, members, cx, cy, columns, rows = _one_cell(n)
    # no command within the wheels moves a steered point faster than this: a condition that
    # holds for every such velocity can never bind, and is left out of the polygon
    fastest = wheel_speed * max(1.0, offset / half_base)
    rows_most = n + 16  # the wheels' 4, the speed's 8, the obstacles' 1, the others' n - 1
    A = np.empty((rows_most, 2))
    b = np.empty(rows_most)
    pair = np.empty(rows_most, np.bool_)
    solved = np.zeros(n, np.bool_)
    others = np.empty(n, np.int64)
    qsx = np.zeros(n)
    qsy = np.zeros(n)
    for i in range(n):
        solved[i] = True
        relaxed[i] = False
        c, s = headings[i, 0], headings[i, 1]
        if not filtered[i]:
            v_out[i] = v_nom[i]
            w_out[i] = w_nom[i]
            qsx[i] = c * v_nom[i] - offset * s * w_nom[i]
            qsy[i] = s * v_nom[i] + offset * c * w_nom[i]
            continue
        # q = J u with J = [[c, -offset s], [s, offset c]]; u = M q with M = J^-1
        q0x = c * v_nom[i] - offset * s * w_nom[i]
        q0y = s * v_nom[i] + offset * c * w_nom[i]
        mv0, mv1 = c, s
        mw0, mw1 = -s / offset, c / offset
        m = 0
        for sv in (-1.0, 1.0):
            for sw in (-1.0, 1.0):
                A[m, 0] = sv * mv0 + sw * half_base * mw0
                A[m, 1] = sv * mv1 + sw * half_base * mw1
                b[m] = wheel_speed
                pair[m] = False
                m += 1
        # the others within reach, listed first without a branch (whether one is in reach is
        # a toss-up the processor cannot guess), in the order the cells give them
        within = 0
        for gy in range(max(cy[i] - 1, 0), min(cy[i] + 2, rows)):
            for gx in range(max(cx[i] - 1, 0), min(cx[i] + 2, columns)):
                cell = gy * columns + gx
                for k in range(start[cell], start[cell + 1]):
                    j = members[k] if n > ONE_CELL else k  # one cell holds them all in order
                    dx = px[i] - px[j]
                    dy = py[i] - py[j]
                    others[within] = j
                    within += (dx * dx + dy * dy <= reach * reach) & (j != i)
        for k in range(within):
            j = others[k]
            dx = px[i] - px[j]
            dy = py[i] - py[j]
            d = distance + margin[i] + margin[j]
            h = dx * dx + dy * dy - d * d
            A[m, 0] = -2.0 * dx
            A[m, 1] = -2.0 * dy
            if not coordinated:
                # each robot of a pair keeps half of the pair's condition, as if the
                # other stood: safe whatever the other does within its own half, zero
                # always allowed
                b[m] = (0.5 if filtered[j] else 1.0) * gamma * h
            elif filtered[j] and not solved[j]:
                # h' = 2 dp . (q_i - q_j) >= -gamma h, with q_j as j went last step (j,
                # choosing later, keeps the condition exactly, knowing where i goes)
                b[m] = gamma * h - 2.0 * (dx * q_last[j, 0] + dy * q_last[j, 1])
            else:
                # with q_j as j goes this step (zero where it stands)
                b[m] = gamma * h - 2.0 * (dx * qsx[j] + dy * qsy[j])
            if b[m] >= 2.0 * math.sqrt(dx * dx + dy * dy) * fastest:
                continue  # never binds
            pair[m] = True
            m += 1
        if mapped:
            value, gx, gy = readings[i, 0], readings[i, 1], readings[i, 2]
            # what it may have gone unseen counts as far as it went towards the obstacle: one
            # driving along an obstacle's edge comes no nearer (a robot at rest: all of it)
            going = math.sqrt(q_last[i, 0] ** 2 + q_last[i, 1] ** 2)
            toward = 1.0
            if going > EPS:
                toward = min(1.0, max(0.0, -(gx * q_last[i, 0] + gy * q_last[i, 1]) / going))
            h = value - radius - margin[i] * toward
            if h < reach:
                along = gx * c + gy * s  # the clearance's rate per unit of v
                A[m, 0] = -along * mv0
                A[m, 1] = -along * mv1
                b[m] = gamma * h
                pair[m] = True
                m += 1
        if feasible(A, b, m, q0x, q0y):  # the wish is safe: passed on as it came
            v_out[i] = v_nom[i]
            w_out[i] = w_nom[i]
            qsx[i] = q0x
            qsy[i] = q0y
            continue
        # the speed's octagon last, after the conditions: where the nearest point without it
        # lies within it, that point is the answer (the solver, taking the conditions in
        # turn, finds the octagon kept and moves nothing)
        speed = max(math.sqrt(q0x * q0x + q0y * q0y), bent_speed)
        capped = m
        if speed < fastest:
            for k in range(8):
                A[capped, 0] = OCTAGON[k, 0]
                A[capped, 1] = OCTAGON[k, 1]
                b[capped] = speed
                pair[capped] = False
                capped += 1
        qx, qy, ok = nearest_in_polygon(A, b, capped, q0x, q0y)
        if not ok:
            relaxed[i] = True
            # too close already: pushed apart no faster than the cap (faster, its motors' lag
            # may carry it into another), and where even that cannot be, come no closer
            for slowest in (speed, 0.0):
                for k in range(m):
                    if pair[k]:
                        b[k] = max(b[k], -slowest * math.sqrt(A[k, 0] ** 2 + A[k, 1] ** 2))
                qx, qy, ok = nearest_in_polygon(A, b, capped, q0x, q0y)
                if ok:
                    break
            if not ok:
                qx, qy = 0.0, 0.0
        qsx[i] = qx
        qsy[i] = qy
        v_out[i] = mv0 * qx + mv1 * qy
        w_out[i] = mw0 * qx + mw1 * qy
