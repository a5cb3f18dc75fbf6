"""Which solver for the barrier filter: the exact per-robot solver against OSQP and Clarabel,
on the same problems, timed in the same run.

    python bench/bench_barrier_solvers.py      # needs osqp and clarabel in the bench environment

The states are bench_barriers.py's (robots on a jittered grid about 0.12 m apart, each
wishing 50 mm/s and a random turn). Each robot's problem is the filter's: the point of a
convex polygon nearest its wished steered-point velocity, the polygon cut by its wheels and by
half of each pair condition with the neighbours within reach (the split every robot can keep
alone). Three ways to solve all of them for one tick:

- ``exact``: the filter's own edge-by-edge solver (compiled), one robot after another;
- ``OSQP per robot``, ``Clarabel per robot``: the same small problems, each set up and solved;
- ``OSQP, the fleet at once``: one QP over every robot's velocity with each pair's whole
  condition (Robotarium's formulation), set up and solved per tick, as a filter whose
  neighbours change must; and warm-started with the pattern kept (its best case).

Reported: time per tick, and how far the per-robot answers of OSQP and Clarabel are from the
exact ones (largest difference in the steered point's velocity) where a polygon is not empty.
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np
from scipy import sparse

sys.path.insert(0, str(Path(__file__).parent))
from bench_barriers import CONFIG, fleet  # noqa: E402
from common import report  # noqa: E402

from stack.safety.polygon_qp import nearest_in_polygon  # noqa: E402
from stack.safety.registry import build_safety_filter  # noqa: E402


def problems(n: int) -> tuple[list[tuple[np.ndarray, np.ndarray, np.ndarray]], list[tuple], np.ndarray]:
    """Per robot (A, b, q0), the fleet's pairs (i, j, a, b_pair) and the (N, 2) wishes."""
    safety = build_safety_filter(CONFIG, list(range(1, n + 1)), "barriers")
    s = safety.settings
    poses, v, w = fleet(n, np.random.default_rng(0))
    c, sn = np.cos(poses[:, 2]), np.sin(poses[:, 2])
    points = poses[:, :2] + s.offset_m * np.column_stack([c, sn])
    wishes = np.column_stack([c * v - s.offset_m * sn * w, sn * v + s.offset_m * c * w])
    out, pairs = [], []
    for i in range(n):
        m_inv = np.array([[c[i], sn[i]], [-sn[i] / s.offset_m, c[i] / s.offset_m]])
        rows = [sv * m_inv[0] + sw * safety.half_base * m_inv[1] for sv in (-1, 1) for sw in (-1, 1)]
        bounds = [safety.wheel_speed] * 4
        for j in range(n):
            dp = points[i] - points[j]
            if j == i or dp @ dp > s.reach_m**2:
                continue
            h = dp @ dp - safety.distance**2
            rows.append(-2 * dp)
            bounds.append(0.5 * s.gamma * h)
            if j > i:
                pairs.append((i, j, -2 * dp, s.gamma * h))
        out.append((np.array(rows), np.array(bounds), wishes[i]))
    return out, pairs, wishes


def exact(robots) -> np.ndarray:
    """(N, 2) answers; NaN where a robot's polygon is empty (cornered)."""
    answers = np.empty((len(robots), 2))
    for k, (A, b, q0) in enumerate(robots):
        qx, qy, ok = nearest_in_polygon(A, b, len(b), q0[0], q0[1])
        answers[k] = (qx, qy) if ok else (math.nan, math.nan)
    return answers


def osqp_each(robots) -> np.ndarray:
    import osqp

    answers = np.empty((len(robots), 2))
    for k, (A, b, q0) in enumerate(robots):
        solver = osqp.OSQP()
        solver.setup(
            sparse.csc_matrix(2 * np.eye(2)), -2 * q0, sparse.csc_matrix(A), -np.inf * np.ones(len(b)), b,
            verbose=False, eps_abs=1e-9, eps_rel=1e-9, polish=False,
        )  # fmt: skip
        answers[k] = solver.solve().x
    return answers


def clarabel_each(robots) -> np.ndarray:
    import clarabel

    settings = clarabel.DefaultSettings()
    settings.verbose = False
    answers = np.empty((len(robots), 2))
    for k, (A, b, q0) in enumerate(robots):
        solver = clarabel.DefaultSolver(
            sparse.csc_matrix(2 * np.eye(2)), -2 * q0, sparse.csc_matrix(A), b,
            [clarabel.NonnegativeConeT(len(b))], settings,
        )  # fmt: skip
        answers[k] = np.array(solver.solve().x)
    return answers


def fleet_qp(robots, pairs, wishes: np.ndarray, warm: bool):
    """One OSQP problem over all 2N velocities; returns a function that solves one tick."""
    import osqp

    n = len(robots)
    rows, cols, vals, upper = [], [], [], []
    r = 0
    for k, (A, b, _) in enumerate(robots):
        for a, bound in zip(A[:4], b[:4], strict=True):  # the wheels
            rows += [r, r]
            cols += [2 * k, 2 * k + 1]
            vals += [a[0], a[1]]
            upper.append(bound)
            r += 1
    for i, j, a, bound in pairs:  # a . (q_i - q_j) <= gamma h
        rows += [r, r, r, r]
        cols += [2 * i, 2 * i + 1, 2 * j, 2 * j + 1]
        vals += [a[0], a[1], -a[0], -a[1]]
        upper.append(bound)
        r += 1
    matrix = sparse.csc_matrix((vals, (rows, cols)), shape=(r, 2 * n))
    hessian = sparse.csc_matrix(2 * sparse.eye(2 * n))
    linear = -2 * wishes.ravel()
    lower, upper = -np.inf * np.ones(r), np.array(upper)

    def setup():
        solver = osqp.OSQP()
        solver.setup(hessian, linear, matrix, lower, upper, verbose=False, eps_abs=1e-6, eps_rel=1e-6)
        return solver

    kept = setup()

    def tick() -> None:
        if warm:
            kept.update(q=linear)
            kept.solve()
        else:
            setup().solve()

    return tick


def per_tick(run, repeats: int) -> float:
    run()
    started = time.perf_counter()
    for _ in range(repeats):
        run()
    return (time.perf_counter() - started) / repeats


def main() -> None:
    rows = []
    for n in (4, 16, 50, 100):
        robots, pairs, wishes = problems(n)
        ours = exact(robots)
        repeats = max(3, 200 // n)
        figures = {
            "exact": per_tick(lambda r=robots: exact(r), repeats),
            "OSQP per robot": per_tick(lambda r=robots: osqp_each(r), repeats),
            "Clarabel per robot": per_tick(lambda r=robots: clarabel_each(r), repeats),
            "OSQP, the fleet at once": per_tick(fleet_qp(robots, pairs, wishes, warm=False), repeats),
            "OSQP, the fleet, warm": per_tick(fleet_qp(robots, pairs, wishes, warm=True), repeats),
        }
        solvable = ~np.isnan(ours[:, 0])  # where the polygon is empty, no answer to compare
        gap_osqp = float(np.abs(osqp_each(robots) - ours)[solvable].max())
        gap_clarabel = float(np.abs(clarabel_each(robots) - ours)[solvable].max())
        base = figures["exact"]
        text = ", ".join(f"{name} {t * 1e3:.3f} ms ({t / base:.0f}x)" for name, t in figures.items())
        rows.append(
            (
                f"{n} robots",
                f"{text}; {int(solvable.sum())} of {n} polygons not empty, where OSQP is within"
                f" {gap_osqp:.1e} m/s of exact, Clarabel {gap_clarabel:.1e}",
            )
        )
        assert math.isfinite(gap_osqp)
    report("barrier solvers, one tick of every robot's problem (mean)", rows)


if __name__ == "__main__":
    main()
