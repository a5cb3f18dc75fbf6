"""The barrier filter's two-variable problem: the incremental solver gives what cutting every edge
of the polygon by all the others gives, on many seeded random polygons (empty ones, parallel
and repeated lines, zero rows, the wish inside)."""

from __future__ import annotations

import math

import numpy as np

from stack.safety.polygon_qp import EPS, nearest_in_polygon


def edge_by_edge(A: np.ndarray, b: np.ndarray, q0: np.ndarray) -> tuple[float, float, bool]:
    """The reference (the filter's solver until it took the conditions in turn): the wish where
    it is inside; else, for each line A[k] q = b[k], the interval all the other rows leave of
    it (each loosened by its tolerance), the point of it nearest the wish's projection, and the
    nearest of those points over every line. m^2 work."""
    m = len(b)
    tolerance = 1e-9 * (1.0 + np.abs(b))
    if (A @ q0 <= b + tolerance).all():
        return float(q0[0]), float(q0[1]), True
    best, answer = math.inf, (0.0, 0.0)
    for k in range(m):
        a = A[k]
        aa = float(a @ a)
        if aa < EPS:
            continue
        p0 = q0 - (a @ q0 - b[k]) / aa * a
        along = np.array([-a[1], a[0]]) / math.sqrt(aa)
        others = np.arange(m) != k
        rate, room, loose = A[others] @ along, b[others] - A[others] @ p0, tolerance[others]
        flat = np.abs(rate) < EPS
        if (room[flat] < -loose[flat]).any():
            continue
        up, down = ~flat & (rate > 0), ~flat & (rate < 0)
        high = ((room[up] + loose[up]) / rate[up]).min(initial=math.inf)
        low = ((room[down] + loose[down]) / rate[down]).max(initial=-math.inf)
        if low > high:
            continue
        q = p0 + min(max(0.0, low), high) * along
        d = float(((q - q0) ** 2).sum())
        if d < best:
            best, answer = d, (float(q[0]), float(q[1]))
    return answer[0], answer[1], best < math.inf


def filter_like(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A polygon as the filter builds one: the wheels' four rows, pair rows -2 dp with bounds
    gamma h - 2 dp . q_j, and the speed's octagon."""
    heading, offset, half_base, wheel = rng.uniform(-math.pi, math.pi), 0.01, 0.025, 0.25
    c, s = math.cos(heading), math.sin(heading)
    mv, mw = np.array([c, s]), np.array([-s / offset, c / offset])
    rows = [sv * mv + sw * half_base * mw for sv in (-1, 1) for sw in (-1, 1)]
    bounds = [wheel] * 4
    for _ in range(int(rng.integers(0, 16))):
        dp = rng.uniform(-0.3, 0.3, 2)
        h = dp @ dp - 0.11**2
        rows.append(-2 * dp)
        bounds.append(4.0 * h - 2 * dp @ rng.uniform(-0.1, 0.1, 2))
    speed = rng.uniform(0.06, 0.3)
    for k in range(8):
        rows.append(np.array([math.cos(k * math.pi / 4), math.sin(k * math.pi / 4)]))
        bounds.append(speed)
    return np.array(rows), np.array(bounds), rng.uniform(-0.3, 0.3, 2)


def random_polygon(rng: np.random.Generator, kind: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    if kind == 4:
        return filter_like(rng)
    m = int(rng.integers(1, 30))
    A = rng.normal(size=(m, 2)) * rng.uniform(0.1, 10.0, (m, 1))
    b = (
        rng.uniform(0.0, 10.0, m) if kind == 3 else rng.uniform(-0.2, 1.0, m)
    )  # kind 3: the wish mostly inside
    if kind == 1:  # lines repeated, scaled, or turned round: parallel edges and empty strips
        copies = rng.integers(0, m, m // 2 + 1)
        A[: len(copies)] = (
            A[copies] * rng.uniform(0.5, 2.0, (len(copies), 1)) * rng.choice([-1, 1], (len(copies), 1))
        )
    if kind == 2:  # a zero row: 0 <= b, true or false
        A[rng.integers(0, m)] = 0.0
    wish = rng.normal(size=2) * (0.1 if kind == 3 else 2.0)
    return np.ascontiguousarray(A), np.ascontiguousarray(b), wish


def test_the_incremental_solver_is_the_edge_by_edge_solver_on_random_polygons():
    rng = np.random.default_rng(7)
    seen = {"empty": 0, "wish inside": 0, "moved": 0}
    for case in range(4000):
        A, b, q0 = random_polygon(rng, case % 5)
        qx, qy, ok = nearest_in_polygon(A, b, len(b), q0[0], q0[1])
        ex, ey, expected_ok = edge_by_edge(A, b, q0)
        assert ok == expected_ok, f"case {case}: {ok} where the reference says {expected_ok}"
        if not ok:
            seen["empty"] += 1
            continue
        seen["wish inside" if (ex, ey) == (q0[0], q0[1]) else "moved"] += 1
        assert abs(qx - ex) <= 1e-9 and abs(qy - ey) <= 1e-9, f"case {case}: {(qx, qy)} != {(ex, ey)}"
    assert min(seen.values()) > 300, seen


def test_the_polygon_of_a_number_of_rows_reads_only_those_rows():
    A = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0]])
    b = np.array([1.0, -2.0, -5.0])  # rows 0 and 1 leave no room; row 2 is left out below
    assert nearest_in_polygon(A, b, 1, 3.0, 0.0) == (1.0, 0.0, True)
    assert not nearest_in_polygon(A, b, 2, 3.0, 0.0)[2]
    qx, qy, ok = nearest_in_polygon(A[[0, 2]].copy(), b[[0, 2]].copy(), 2, 3.0, 0.0)
    assert ok and abs(qx - 1.0) < 1e-8 and abs(qy + 5.0) < 1e-8  # within the rows' tolerance
