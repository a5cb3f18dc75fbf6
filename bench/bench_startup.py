"""What a user waits for in a fresh process: the CLI's help and usage errors, and a whole
``arena plan``, each beside ``python -c "import numpy, cv2"`` timed in the same run.

    python bench/bench_startup.py [--repeats 7]

``arena plan`` runs the maze with Informed RRT* at a 0.1 s budget, on ten
seeds: every one must solve (the budget is planning time, not loading), and
its whole process is timed with the kernels compiled ahead of time (as ``make``
installs them) and with numba's JIT from its cache (``MICROBOT_ARENA_JIT=1``); so is
a short ``arena run`` on the twin under the barriers.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from common import report  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
PLAN = ["plan", "--scenario", "maze", "--planner", "informed", "--time-limit", "0.1", "--json"]
SHORT_RUN = [
    "run", "four_robots", "--safety", "barriers", "--feedback", "truth", "--duration", "5",
    "--rerun", "off", "--no-progress", "--force", "--out", "/tmp/bench-startup-run",
]  # fmt: skip
"""A short run on the twin: the barrier filter's and the twin's wheel kernels, compiled ahead
like the planners', load without numba."""


def wall(argv: list[str], env: dict[str, str] | None = None) -> tuple[float, subprocess.CompletedProcess]:
    started = time.perf_counter()
    done = subprocess.run(argv, capture_output=True, text=True, cwd=ROOT, env=env)
    return time.perf_counter() - started, done


def median_wall(argv: list[str], repeats: int, env: dict[str, str] | None = None) -> float:
    wall(argv, env)  # the files in the page cache, as for a user's second command
    return statistics.median(wall(argv, env)[0] for _ in range(repeats))


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeats", type=int, default=7)
    repeats = parser.parse_args().repeats
    python = sys.executable
    arena = [python, "-m", "arena.cli"]
    base = median_wall([python, "-c", "import numpy, cv2"], repeats)
    rows = [("python -c 'import numpy, cv2' (baseline)", f"{base * 1e3:.0f} ms")]
    for name, argv in [
        ("arena --help", [*arena, "--help"]),
        ("arena plan --help", [*arena, "plan", "--help"]),
        ("arena run --help", [*arena, "run", "--help"]),
        ("arena plan --nodes x (usage error)", [*arena, "plan", "--nodes", "x"]),
    ]:
        t = median_wall(argv, repeats)
        rows.append((name, f"{t * 1e3:.0f} ms, {t / base:.2f}x baseline"))
    report("fresh processes: help and usage errors (median)", rows)

    jit_env = {**os.environ, "MICROBOT_ARENA_JIT": "1"}
    rows = []
    for label, env in [("kernels compiled ahead", None), ("numba JIT, cached", jit_env)]:
        walls, budgets, solved = [], [], 0
        for seed in range(10):
            t, done = wall([*arena, *PLAN, "--seed", str(seed)], env)
            result = json.loads(done.stdout)
            walls.append(t)
            budgets.append(result["time_s"])
            solved += bool(result["solved"])
        t = statistics.median(walls)
        rows.append(
            (
                f"arena plan maze, 0.1 s, {label}",
                f"{t * 1e3:.0f} ms whole process, {t / base:.2f}x baseline; solved {solved}/10; "
                f"planning {statistics.median(budgets) * 1e3:.0f} ms median",
            )
        )
    report("fresh processes: a whole arena plan (median of 10 seeds)", rows)

    rows = []
    for label, env in [("kernels compiled ahead", None), ("numba JIT, cached", jit_env)]:
        t = median_wall([*arena, *SHORT_RUN], repeats, env)
        rows.append((f"arena run, {label}", f"{t * 1e3:.0f} ms whole process, {t / base:.2f}x baseline"))
    report("fresh processes: a 5-s truth-fed arena run of four_robots under the barriers (median)", rows)


if __name__ == "__main__":
    main()
