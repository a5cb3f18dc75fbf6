"""The barrier filter's time per control tick at 4 to 500 robots, beside Robotarium's unicycle
barrier certificate on the same states (up to 100 robots) and a raw pymunk step, timed in the
same run; and the whole truth-fed control tick (the heading PID, the filter, the wheel
commands) at the same sizes.

    python bench/bench_barriers.py [--robotarium CHECKOUT]

States are random and feasible: robots on a jittered grid (about 0.12 m apart), each
wishing 50 mm/s and a random turn. Robotarium's certificate (``rps``, a cvxopt QP over the
whole fleet) is the peer: it goes into the bench environment only, never the package.
``CHECKOUT`` is a checkout of its repository (robotarium_python_simulator, whose ``rps``
folder is put on the path) with ``pip install cvxopt`` done; it is given our robots'
distance between steered points, steering offset and wheel speed.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np
import pymunk

sys.path.insert(0, str(Path(__file__).parent))
from common import median_seconds, report  # noqa: E402

from stack.config import load_config  # noqa: E402
from stack.control.heading_pid import HeadingPID  # noqa: E402
from stack.kinematics import DiffDrive  # noqa: E402
from stack.safety.registry import build_safety_filter  # noqa: E402

CONFIG = load_config("four_robots")


def fleet(n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    side = math.ceil(math.sqrt(n))
    cells = np.array([(i % side, i // side) for i in range(n)], dtype=float)
    xy = 0.1 + cells * 0.12 + rng.uniform(-0.01, 0.01, (n, 2))
    poses = np.column_stack([xy, rng.uniform(-math.pi, math.pi, n)])
    return poses, np.full(n, 0.05), rng.uniform(-1.0, 1.0, n)


def pymunk_step(n: int) -> float:
    space = pymunk.Space()
    for i in range(n):
        body = pymunk.Body(0.12, pymunk.moment_for_box(0.12, (0.06, 0.06)))
        body.position = (0.1 + 0.12 * (i % 10), 0.1 + 0.12 * (i // 10))
        space.add(body, pymunk.Poly.create_box(body, (0.06, 0.06)))
    return median_seconds(lambda: space.step(1 / 240), repeats=200, warmup=10)


def robotarium(checkout: Path | None, distance: float, offset: float, speed: float):
    """Robotarium's unicycle barrier certificate, or None without a checkout."""
    if checkout is None:
        return None
    sys.path.insert(0, str(checkout))
    from rps.utilities.barrier_certificates import create_uni_barrier_certificate

    return create_uni_barrier_certificate(
        safety_radius=distance, projection_distance=offset, velocity_magnitude_limit=speed
    )


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--robotarium", type=Path, help="a checkout of robotarium_python_simulator")
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    rows = []
    drive = DiffDrive(
        wheel_radius_m=CONFIG.robot.wheel_radius_m,
        wheel_base_m=CONFIG.robot.wheel_base_m,
        max_wheel_rpm=CONFIG.robot.max_wheel_rpm,
    )
    for n in (4, 16, 50, 100, 200, 500):
        safety = build_safety_filter(CONFIG, list(range(1, n + 1)), "barriers")
        poses, v, w = fleet(n, rng)
        active = np.ones(n, bool)
        safety(poses, v, w, active, 0.0)  # compiled on first use
        call = (safety, poses, v, w, active)
        seconds = median_seconds(lambda c=call: c[0](*c[1:], 0.0), repeats=200, warmup=5)
        step = pymunk_step(n)
        figure = f"{seconds * 1e3:.3f} ms a tick = {seconds / step:.0f}x a pymunk step of {n} bodies"
        pid = HeadingPID.from_config(CONFIG, n)
        targets = poses[:, :2] + rng.uniform(-0.05, 0.05, (n, 2))
        dt = np.full(n, 1 / 30)

        def tick(c=call, pid=pid, targets=targets, dt=dt) -> None:
            v, w, _ = pid.step(c[1], targets, dt)
            v, w, _ = c[0](c[1], v, w, c[4], 0.0)
            drive.saturate(*drive.wheel_rpm(v, w))

        whole = median_seconds(tick, repeats=200, warmup=5)
        figure += f"; whole control tick {whole * 1e3:.3f} ms"
        peer = None
        if n <= 100:
            peer = robotarium(args.robotarium, safety.distance, safety.settings.offset_m, safety.wheel_speed)
        if peer is not None:
            dxu, x = np.vstack([v, w]), poses.T.copy()
            theirs = median_seconds(lambda f=peer, d=dxu, s=x: f(d, s), repeats=20, warmup=2)
            figure += (
                f"; Robotarium's {theirs * 1e3:.2f} ms: the filter is {seconds / theirs:.1%} of it,"
                f" the whole tick {whole / theirs:.1%}"
            )
        rows.append((f"{n} robots", figure))
    report("barrier filter, one control tick (median)", rows)


if __name__ == "__main__":
    main()
