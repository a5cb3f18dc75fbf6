"""The compiled core of RRT* and Informed RRT*: one tree, grown in chunks of iterations.

RRT* (Karaman and Frazzoli, "Sampling-based algorithms for optimal motion
planning", IJRR 2011): sample a point; take the nearest tree node; steer at
most epsilon towards the sample; if the edge is free, give the new node the
neighbour within the rewiring radius that reaches it at least cost as its
parent, then rewire every neighbour that the new node reaches more cheaply.
The radius is fixed (the reference system's R) or shrinks as
min(gamma (log n / n)^(1/2), epsilon) with gamma above Karaman and Frazzoli's
bound for the plane.

Informed RRT* (Gammell, Srinivasa and Barfoot, "Informed RRT*", IROS 2014):
once a route to the goal of length c_best exists, samples are drawn only from
the ellipse with the start and goal as foci and c_best as its major axis: no
point outside it can shorten the route.

The tree lives in preallocated arrays; nearest and near queries use a grid of
buckets that nodes are added to and never rebuilt. Random numbers come from
the caller (a seeded numpy Generator), so runs repeat exactly.
"""

from __future__ import annotations

import math

import numpy as np

from stack.compiled import entry, inner
from stack.planning.collision import point_free, probe_blocked, segment_free

# Indices into the int state vector.
N_NODES, N_ITER, N_GOAL = 0, 1, 2
# Indices into the float parameter vector.
(P_EPS, P_RADIUS, P_GAMMA, P_BIAS, P_BUCKET, P_GX, P_GY, P_SX, P_SY, P_W, P_H, P_RES, P_GUARD, P_PROBE) = (
    range(14)
)


class Tree:
    """Preallocated arrays of one search tree."""

    def __init__(self, capacity: int, width_m: float, height_m: float, bucket_m: float) -> None:
        self.nodes = np.zeros((capacity, 2))
        self.parent = np.full(capacity, -1, np.int64)
        self.cost = np.zeros(capacity)
        self.first_child = np.full(capacity, -1, np.int64)
        self.next_sibling = np.full(capacity, -1, np.int64)
        self.bucket_next = np.full(capacity, -1, np.int64)
        self.bx = max(1, int(math.ceil(width_m / bucket_m)))
        self.by = max(1, int(math.ceil(height_m / bucket_m)))
        self.bucket_head = np.full(self.bx * self.by, -1, np.int64)
        self.goal_nodes = np.full(capacity, -1, np.int64)
        self.state = np.zeros(3, np.int64)
        self.scratch = np.zeros(capacity, np.int64)
        self.scratch_cost = np.zeros(capacity)
        self.stack = np.zeros(capacity, np.int64)
        self.near_d = np.zeros(capacity)

    @property
    def size(self) -> int:
        return int(self.state[N_NODES])


@inner
def _bucket_of(x: float, y: float, size: float, bx: int, by: int) -> int:
    i = min(max(int(x / size), 0), bx - 1)
    j = min(max(int(y / size), 0), by - 1)
    return j * bx + i


@entry("void(f8[:, ::1], i8[::1], f8[::1], i8[::1], i8[::1], i8[::1], f8, f8, f8, i8, i8)")
def add_root(nodes, parent, cost, bucket_head, bucket_next, state, x, y, size, bx, by):
    nodes[0, 0] = x
    nodes[0, 1] = y
    parent[0] = -1
    cost[0] = 0.0
    b = _bucket_of(x, y, size, bx, by)
    bucket_next[0] = bucket_head[b]
    bucket_head[b] = 0
    state[N_NODES] = 1


@inner
def _nearest(nodes, bucket_head, bucket_next, x, y, size, bx, by):
    ci = min(max(int(x / size), 0), bx - 1)
    cj = min(max(int(y / size), 0), by - 1)
    best = -1
    best_d2 = math.inf
    ring = 0
    max_ring = max(bx, by)
    while ring <= max_ring:
        # every node in rings beyond this one is at least (ring - 1) * size away
        if best >= 0 and (ring - 1) * size > 0 and ((ring - 1) * size) ** 2 > best_d2:
            break
        for j in range(cj - ring, cj + ring + 1):
            if j < 0 or j >= by:
                continue
            for i in range(ci - ring, ci + ring + 1):
                if i < 0 or i >= bx:
                    continue
                if abs(i - ci) != ring and abs(j - cj) != ring:
                    continue
                k = bucket_head[j * bx + i]
                while k >= 0:
                    d2 = (nodes[k, 0] - x) ** 2 + (nodes[k, 1] - y) ** 2
                    if d2 < best_d2:
                        best_d2 = d2
                        best = k
                    k = bucket_next[k]
        ring += 1
    return best


@inner
def _near(nodes, bucket_head, bucket_next, x, y, radius, size, bx, by, out, out_d):
    """Nodes within ``radius`` of (x, y) into ``out``, their distances into ``out_d``; returns how many."""
    reach = int(math.ceil(radius / size))
    ci = min(max(int(x / size), 0), bx - 1)
    cj = min(max(int(y / size), 0), by - 1)
    r2 = radius * radius
    count = 0
    for j in range(max(cj - reach, 0), min(cj + reach + 1, by)):
        for i in range(max(ci - reach, 0), min(ci + reach + 1, bx)):
            k = bucket_head[j * bx + i]
            while k >= 0:
                d2 = (nodes[k, 0] - x) ** 2 + (nodes[k, 1] - y) ** 2
                if d2 <= r2:
                    out[count] = k
                    out_d[count] = math.sqrt(d2)
                    count += 1
                k = bucket_next[k]
    return count


@inner
def _unlink_child(first_child, next_sibling, parent_node, child):
    k = first_child[parent_node]
    if k == child:
        first_child[parent_node] = next_sibling[child]
        return
    while k >= 0:
        if next_sibling[k] == child:
            next_sibling[k] = next_sibling[child]
            return
        k = next_sibling[k]


@inner
def _shift_subtree_costs(first_child, next_sibling, cost, root, delta, stack):
    top = 0
    k = first_child[root]
    while k >= 0:
        stack[top] = k
        top += 1
        k = next_sibling[k]
    while top > 0:
        top -= 1
        node = stack[top]
        cost[node] += delta
        k = first_child[node]
        while k >= 0:
            stack[top] = k
            top += 1
            k = next_sibling[k]


@entry("Tuple((f8, i8))(f8[:, ::1], f8[::1], i8[::1], i8[::1], f8, f8)")
def best_goal(nodes, cost, goal_nodes, state, gx, gy):
    """Cheapest route cost through a node that connects to the goal, and that node."""
    best = math.inf
    which = -1
    for g in range(state[N_GOAL]):
        k = goal_nodes[g]
        c = cost[k] + math.hypot(nodes[k, 0] - gx, nodes[k, 1] - gy)
        if c < best:
            best = c
            which = k
    return best, which


@entry(
    "void(f8[:, ::1], i8[::1], f8[::1], i8[::1], i8[::1], i8[::1], i8[::1], i8[::1], i8[::1],"
    " i8[::1], f8[::1], i8[::1], f8[::1], f8[:, ::1], f8[::1], u1[:, ::1], i8, i8, i8, b1, b1)"
)
def grow(
    nodes,
    parent,
    cost,
    first_child,
    next_sibling,
    bucket_head,
    bucket_next,
    goal_nodes,
    state,
    scratch,
    scratch_cost,
    stack,
    near_d,
    randoms,
    params,
    grid,
    bx,
    by,
    max_nodes,
    informed,
    shrinking,
):
    """Run one iteration per row of ``randoms`` (uniform [0, 1) triples); stop at ``max_nodes``."""
    eps = params[P_EPS]
    size = params[P_BUCKET]
    gx, gy, sx, sy = params[P_GX], params[P_GY], params[P_SX], params[P_SY]
    width, height, res = params[P_W], params[P_H], params[P_RES]
    probe = params[P_PROBE]
    c_min = math.hypot(gx - sx, gy - sy)
    cx, cy = 0.5 * (sx + gx), 0.5 * (sy + gy)
    ax = (gx - sx) / c_min if c_min > 0 else 1.0
    ay = (gy - sy) / c_min if c_min > 0 else 0.0
    for row in range(randoms.shape[0]):
        if state[N_NODES] >= max_nodes:
            return
        state[N_ITER] += 1
        u1, u2, u3 = randoms[row, 0], randoms[row, 1], randoms[row, 2]
        c_best = math.inf
        if informed and state[N_GOAL] > 0:
            c_best, _ = best_goal(nodes, cost, goal_nodes, state, gx, gy)
        if u3 < params[P_BIAS]:
            qx, qy = gx, gy
        elif c_best < math.inf:
            # uniform in the ellipse: a point of the unit disc, stretched and turned
            rad = math.sqrt(u1)
            ang = 2.0 * math.pi * u2
            a = 0.5 * c_best
            b = 0.5 * math.sqrt(max(c_best * c_best - c_min * c_min, 0.0))
            px, py = a * rad * math.cos(ang), b * rad * math.sin(ang)
            qx = cx + ax * px - ay * py
            qy = cy + ay * px + ax * py
            if qx < 0.0 or qy < 0.0 or qx > width or qy > height:
                continue
        else:
            qx, qy = u1 * width, u2 * height

        near_k = _nearest(nodes, bucket_head, bucket_next, qx, qy, size, bx, by)
        nx, ny = nodes[near_k, 0], nodes[near_k, 1]
        d = math.hypot(qx - nx, qy - ny)
        if d == 0.0:
            continue
        if d > eps:
            qx = nx + (qx - nx) * eps / d
            qy = ny + (qy - ny) * eps / d
            d = eps
        if not point_free(qx, qy, grid, res):
            continue
        if not segment_free(nx, ny, qx, qy, grid, res):
            continue

        n = state[N_NODES]
        if shrinking:
            radius = min(params[P_GAMMA] * math.sqrt(math.log(n + 1) / (n + 1)), eps)
        else:
            radius = params[P_RADIUS]
        count = _near(nodes, bucket_head, bucket_next, qx, qy, radius, size, bx, by, scratch, near_d)

        # choose the parent: cheapest first, the first with a free edge wins; only
        # neighbours that would beat the nearest node, and that the probe does not
        # already refuse, are ranked at all
        best_parent = near_k
        best_cost = cost[near_k] + d
        better = 0
        for m in range(count):
            k = scratch[m]
            c_k = cost[k] + near_d[m]
            if c_k < best_cost - 1e-12 and not probe_blocked(
                nodes[k, 0], nodes[k, 1], qx, qy, near_d[m], grid, res, probe
            ):
                stack[better] = k
                scratch_cost[better] = c_k
                better += 1
        if better > 0:
            order = np.argsort(scratch_cost[:better])
            for m in order:
                k = stack[m]
                if segment_free(nodes[k, 0], nodes[k, 1], qx, qy, grid, res):
                    best_parent = k
                    best_cost = scratch_cost[m]
                    break

        nodes[n, 0] = qx
        nodes[n, 1] = qy
        parent[n] = best_parent
        cost[n] = best_cost
        first_child[n] = -1
        next_sibling[n] = first_child[best_parent]
        first_child[best_parent] = n
        b = _bucket_of(qx, qy, size, bx, by)
        bucket_next[n] = bucket_head[b]
        bucket_head[b] = n
        state[N_NODES] = n + 1

        # rewire the neighbours the new node reaches more cheaply
        for m in range(count):
            k = scratch[m]
            if k == best_parent:
                continue
            through = best_cost + near_d[m]
            if (
                through < cost[k] - 1e-12
                and not probe_blocked(qx, qy, nodes[k, 0], nodes[k, 1], near_d[m], grid, res, probe)
                and segment_free(qx, qy, nodes[k, 0], nodes[k, 1], grid, res)
            ):
                _unlink_child(first_child, next_sibling, parent[k], k)
                parent[k] = n
                next_sibling[k] = first_child[n]
                first_child[n] = k
                delta = through - cost[k]
                cost[k] = through
                _shift_subtree_costs(first_child, next_sibling, cost, k, delta, stack)

        if math.hypot(gx - qx, gy - qy) <= eps and segment_free(qx, qy, gx, gy, grid, res):
            goal_nodes[state[N_GOAL]] = n
            state[N_GOAL] += 1
