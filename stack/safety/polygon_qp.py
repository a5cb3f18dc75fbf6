"""The point of a convex polygon of the plane nearest a given point, compiled (numba): the
barrier filter's problem for one robot (:mod:`stack.safety.barrier_kernel`), a quadratic
program of two variables whose constraints are a few dozen half-planes ``A q <= b``.
"""

from __future__ import annotations

import math

from stack.compiled import entry, inner

EPS = 1e-12
"""A row this short (squared) is no condition; a rate this small, parallel."""


@inner
def feasible(A, b, m, qx, qy):
    """Whether (qx, qy) keeps rows ``:m`` (each loosened by its tolerance)."""
    for k in range(m):
        if A[k, 0] * qx + A[k, 1] * qy > b[k] + 1e-9 * (1.0 + abs(b[k])):
            return False
    return True


@inner
def _interval(A, b, m, skip, px, py, dx, dy):
    """The interval of t that rows ``:m`` (but ``skip``) leave of the line p + t d, each
    loosened by its tolerance: (low, high), low > high where they leave none."""
    low, high = -math.inf, math.inf
    for j in range(m):
        if j == skip:
            continue
        rate = A[j, 0] * dx + A[j, 1] * dy
        room = b[j] - (A[j, 0] * px + A[j, 1] * py)
        tolerance = 1e-9 * (1.0 + abs(b[j]))
        if abs(rate) < EPS:
            if room < -tolerance:
                return math.inf, -math.inf
        elif rate > 0.0:
            high = min(high, (room + tolerance) / rate)
        else:
            low = max(low, (room + tolerance) / rate)
        if low > high:
            break
    return low, high


@inner
def _on_line(A, b, m, k, skip, q0x, q0y):
    """The point of line ``A[k] q = b[k]`` nearest the wish that rows ``:m`` (but ``skip``)
    allow, and its squared distance to the wish (inf where they allow none)."""
    ax, ay = A[k, 0], A[k, 1]
    aa = ax * ax + ay * ay
    t0 = (ax * q0x + ay * q0y - b[k]) / aa
    px = q0x - t0 * ax  # the wish projected onto the line
    py = q0y - t0 * ay
    norm = math.sqrt(aa)
    dx, dy = -ay / norm, ax / norm  # along the line
    low, high = _interval(A, b, m, skip, px, py, dx, dy)
    if low > high:
        return 0.0, 0.0, math.inf
    t = min(max(0.0, low), high)
    qx, qy = px + t * dx, py + t * dy
    return qx, qy, (qx - q0x) ** 2 + (qy - q0y) ** 2


@entry("Tuple((f8, f8, b1))(f8[:, ::1], f8[::1], i8, f8, f8)")
def nearest_in_polygon(A, b, m, q0x, q0y):
    """The point of {q : A[:m] q <= b[:m]} nearest (q0x, q0y), and whether there is one.

    Seidel's incremental way: the conditions are taken in turn, keeping the nearest point
    of those taken so far. A condition it keeps changes nothing; one it breaks moves the
    nearest point onto that condition's line (the objective is convex), to the point of the
    interval the earlier conditions leave there nearest the wish's projection, or to none
    where they leave none. O(m) where few conditions move it (the wish mostly kept, or bent
    by a few), m^2 / 2 at worst, against m^2 always for cutting every edge by all the others.

    The point found is then refined on the lines through it (within 1e-6 of it, usually
    one or two): the nearest of each such line's points that every condition allows, each
    condition loosened by its tolerance. That is exactly what cutting every edge by all the
    others finds, to rounding, also at a vertex of lines that meet at a shallow angle (where
    the tolerances move the two lines' points apart by more than 1e-9)."""
    qx, qy = q0x, q0y
    moved = False
    for k in range(m):
        ax, ay = A[k, 0], A[k, 1]
        if ax * qx + ay * qy <= b[k] + 1e-9 * (1.0 + abs(b[k])):
            continue
        if ax * ax + ay * ay < EPS:
            return 0.0, 0.0, False  # 0 . q <= b < 0: nothing keeps it
        qx, qy, d = _on_line(A, b, k, k, -1, q0x, q0y)
        if d == math.inf:
            return 0.0, 0.0, False
        moved = True
    if not moved:
        return qx, qy, True
    best = math.inf
    bx, by = qx, qy
    for k in range(m):
        ax, ay = A[k, 0], A[k, 1]
        if ax * ax + ay * ay < EPS or abs(ax * qx + ay * qy - b[k]) > 1e-6 * (1.0 + abs(b[k])):
            continue
        x, y, d = _on_line(A, b, m, k, k, q0x, q0y)
        if d < best:
            best, bx, by = d, x, y
    return bx, by, True
