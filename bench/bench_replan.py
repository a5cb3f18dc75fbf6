"""What a replan costs the loop: the detours robots plan round the robots that hold them up.

    python bench/bench_replan.py

Two robots meet head on in a corridor and four cross at the table's middle
(the meetings the safety filters are tested on), on the twin with truth
feedback, several seeds. Every call of the replanner that planned a detour is
timed: the loop waits for it, so its worst case is set beside the control
period (one camera frame, 33 ms). Baseline, in the same run: a fresh
``python -c "import numpy, cv2"``.
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tests.conftest import build_config  # noqa: E402
from twin.runs import twin_mission  # noqa: E402

CORRIDOR = [
    {"kind": "rect", "center_m": [0.60, 0.24], "size_m": [0.70, 0.02]},
    {"kind": "rect", "center_m": [0.60, 0.56], "size_m": [0.70, 0.02]},
]
HEAD_ON = [
    {"id": 1, "start_xy_m": [0.30, 0.40], "start_heading_deg": 0.0, "goal_xy_m": [0.90, 0.40]},
    {"id": 2, "start_xy_m": [0.90, 0.40], "start_heading_deg": 180.0, "goal_xy_m": [0.30, 0.40]},
]
CROSSING = [
    {"id": 1, "start_xy_m": [0.30, 0.40], "start_heading_deg": 0.0, "goal_xy_m": [0.90, 0.40]},
    {"id": 2, "start_xy_m": [0.90, 0.40], "start_heading_deg": 180.0, "goal_xy_m": [0.30, 0.40]},
    {"id": 3, "start_xy_m": [0.60, 0.12], "start_heading_deg": 90.0, "goal_xy_m": [0.60, 0.68]},
    {"id": 4, "start_xy_m": [0.60, 0.68], "start_heading_deg": -90.0, "goal_xy_m": [0.60, 0.12]},
]


def timed_replans(robots: list, obstacles: list, seed: int) -> tuple[list[float], int]:
    config = build_config("four_robots", robots, obstacles, control={"pid": {"linear_speed_m_s": 0.04}})
    _, mission = twin_mission(config, feedback="truth", seed=seed, planner_workers=1)
    replanner, times = mission._parts.replanner, []  # what the bench times
    step = replanner.step

    def timed(now_s: float) -> None:
        before = sum(r.replans for r in mission.view().robots)
        start = time.perf_counter()
        step(now_s)
        took = time.perf_counter() - start
        if sum(r.replans for r in mission.view().robots) > before:
            times.append(took)

    replanner.step = timed  # type: ignore[method-assign]
    try:
        mission.survey()
        mission.commands.plan_all()
        mission.commands.start_all()
        report = mission.run(240.0)
    finally:
        mission.close()
    return times, sum(r.reached for r in report.robots.values())


def main() -> None:
    start = time.perf_counter()
    subprocess.run([sys.executable, "-c", "import numpy, cv2"], check=True)
    baseline = time.perf_counter() - start
    print(f"baseline: python -c 'import numpy, cv2' {baseline * 1e3:.0f} ms")
    for name, robots, obstacles in (
        ("head-on in a corridor", HEAD_ON, CORRIDOR),
        ("four crossing", CROSSING, []),
    ):
        times: list[float] = []
        reached = 0
        for seed in range(5):
            found, arrived = timed_replans(robots, obstacles, seed)
            times += found
            reached += arrived
        if not times:
            print(f"{name}: no replan in 5 seeds ({reached} arrivals)")
            continue
        print(
            f"{name}: {len(times)} replans in 5 seeds ({reached}/{5 * len(robots)} arrivals); "
            f"median {statistics.median(times) * 1e3:.1f} ms, worst {max(times) * 1e3:.1f} ms "
            f"= {max(times) / (1 / 30):.2f} control periods"
        )


if __name__ == "__main__":
    main()
