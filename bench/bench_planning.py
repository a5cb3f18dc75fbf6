"""Planning: speed and route quality against the exact shortest route, and against OMPL.

    python bench/bench_planning.py          (OMPL part needs the bench extra: pip install -e ".[bench]")

Cost ratios are route length / the visibility-graph reference (stack.planning.visibility).
"Valid" is the exact check of every cell every segment passes through.
"""

from __future__ import annotations

import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from common import report  # noqa: E402

from stack.config import load_config  # noqa: E402
from stack.geometry import obstacle_outline  # noqa: E402
from stack.metrics.run_metrics import path_length  # noqa: E402
from stack.occupancy import map_from_config  # noqa: E402
from stack.planning.collision import jump_grid, route_is_valid, segment_free  # noqa: E402
from stack.planning.fleet import FleetPlanner, RobotTask  # noqa: E402
from stack.planning.planner import load_compiled, plan_route  # noqa: E402
from stack.planning.registry import own_settings  # noqa: E402
from stack.planning.visibility import shortest_route  # noqa: E402

SCENARIOS = ("maze", "geometric", "concave_rooms")
REFERENCE_MINUTES = {"maze": 5.66, "geometric": 10.34, "concave_rooms": 24.22}
"""The reference system's compute times for these scenarios (its own maps and parameters)."""


def problem(name: str):
    config = load_config(name)
    occupancy = map_from_config(config, [obstacle_outline(o) for o in config.scenario.obstacles])
    robot = config.scenario.robots[0]
    _, optimum = shortest_route(occupancy, np.array(robot.start_xy_m), np.array(robot.goal_xy_m))
    return config, occupancy, np.array(robot.start_xy_m), np.array(robot.goal_xy_m), optimum


def ours(name: str, params, seeds=range(5)):
    config, occupancy, start, goal, optimum = problem(name)
    runs = [plan_route(occupancy, start, goal, params, seed=s) for s in seeds]
    return {
        "time_ms": statistics.median(r.time_s for r in runs) * 1e3,
        "ratio_median": statistics.median(r.cost / optimum for r in runs),
        "ratio_max": max(r.cost / optimum for r in runs),
        "valid": sum(route_is_valid(occupancy, r.route) for r in runs) / len(runs),
        "solved": sum(r.solved for r in runs) / len(runs),
    }


def section_reference() -> None:
    rows = []
    for name in SCENARIOS:
        config = load_config(name)
        params = config.planner.model_copy(
            update={
                "planner": "rrtstar",
                "nodes": 3000,
                "epsilon_m": 0.1,
                "rrtstar": {"radius_m": 0.4},
                "shortcut": False,
            }
        )
        s = ours(name, params)
        rows.append(
            (
                f"{name}: rrtstar N 3000, eps 0.1 m, R 0.4 m, no post-processing",
                f"{s['time_ms']:.0f} ms, cost ratio {s['ratio_median']:.4f} (max {s['ratio_max']:.4f}), "
                f"valid {s['valid']:.0%}; the reference system took {REFERENCE_MINUTES[name]} min on its map",
            )
        )
    report("the reference algorithm with the reference parameters (median of 5 seeds)", rows)


def section_default() -> None:
    rows = []
    for name in SCENARIOS:
        config = load_config(name)
        for planner in ("rrtstar", "informed"):
            params = config.planner.model_copy(update={"planner": planner})
            s = ours(name, params, seeds=range(10))
            rows.append(
                (
                    f"{name}: {planner} N {params.nodes}, R {own_settings(params)['radius_m']} m + shortcut",
                    f"{s['time_ms']:.0f} ms, cost ratio median {s['ratio_median']:.4f} "
                    f"max {s['ratio_max']:.4f}, valid {s['valid']:.0%}",
                )
            )
    report("default planner settings (median of 10 seeds)", rows)


def section_fleet() -> None:
    config = load_config("four_robots")
    obstacles = [obstacle_outline(o) for o in config.scenario.obstacles]
    tasks = [RobotTask(r.id, r.start_xy_m, r.goal_xy_m) for r in config.scenario.robots]
    rows = []
    for workers in (1, 2):
        with FleetPlanner(config, workers=workers) as planner:
            planner.plan(obstacles, tasks)  # pool start-up and compiled code loading
            times = []
            for seed in range(5):
                started = time.perf_counter()
                planner.plan(obstacles, tasks, seed=seed)
                times.append(time.perf_counter() - started)
        rows.append(
            (f"four_robots, 4 routes, {workers} worker(s)", f"{statistics.median(times) * 1e3:.0f} ms")
        )
    report("many robots: all routes of four_robots, wall time (median of 5)", rows)


def ompl_solve(ompl, name: str, planner_name: str, budget_s: float, exact: bool, seed: int):
    ob, og, ou = ompl
    config, occupancy, start, goal, optimum = problem(name)
    grid, res = jump_grid(occupancy), occupancy.resolution_m
    space = ob.RealVectorStateSpace(2)
    bounds = ob.RealVectorBounds(2)
    bounds.setLow(0, 0.0)
    bounds.setHigh(0, occupancy.width_m)
    bounds.setLow(1, 0.0)
    bounds.setHigh(1, occupancy.height_m)
    space.setBounds(bounds)
    setup = og.SimpleSetup(space)

    def valid(state) -> bool:
        x, y = state[0], state[1]
        c, r = int(x / res), int(y / res)
        return 0 <= x and 0 <= y and r < grid.shape[0] and c < grid.shape[1] and bool(grid[r, c])

    setup.setStateValidityChecker(valid)
    info = setup.getSpaceInformation()
    if exact:

        class ExactMotion(ob.MotionValidator):
            def checkMotion(self, a, b, *rest):
                return bool(segment_free(a[0], a[1], b[0], b[1], grid, res))

        validator = ExactMotion(info)
        info.setMotionValidator(validator)
    s, g = space.allocState(), space.allocState()
    s[0], s[1] = start
    g[0], g[1] = goal
    setup.setStartAndGoalStates(s, g)
    setup.setOptimizationObjective(ob.PathLengthOptimizationObjective(info))
    ou.RNG.setSeed(seed + 1)
    planner = getattr(og, planner_name)(info)
    setup.setPlanner(planner)
    setup.setup()
    started = time.perf_counter()
    setup.solve(budget_s)
    elapsed = time.perf_counter() - started
    if not setup.haveExactSolutionPath():
        return None, elapsed, False
    path = setup.getSolutionPath()
    points = np.array([[path.getState(i)[0], path.getState(i)[1]] for i in range(path.getStateCount())])
    return path_length(points) / optimum, elapsed, route_is_valid(occupancy, points)


def section_ompl() -> None:
    try:
        from ompl import base as ob
        from ompl import geometric as og
        from ompl import util as ou
    except ImportError:
        print("\n(OMPL comparison skipped: install the bench extra, pip install -e '.[bench]')")
        return
    ou.setLogLevel(ou.LOG_NONE)
    ompl = (ob, og, ou)
    seeds = range(3)
    for budget in (0.05, 0.2, 1.0):
        rows = []
        for name in SCENARIOS:
            config = load_config(name)
            params = config.planner.model_copy(
                update={"planner": "informed", "nodes": 1_000_000, "time_limit_s": budget * 0.8}
            )
            mine = ours(name, params, seeds=seeds)
            rows.append(
                (
                    f"{name}: microbot-arena informed + shortcut",
                    f"ratio median {mine['ratio_median']:.4f} max {mine['ratio_max']:.4f}, "
                    f"valid {mine['valid']:.0%}, {mine['time_ms']:.0f} ms",
                )
            )
            for planner_name in ("RRTstar", "InformedRRTstar"):
                for exact, label in ((True, "exact checks"), (False, "default checks")):
                    outcomes = [ompl_solve(ompl, name, planner_name, budget, exact, seed) for seed in seeds]
                    ratios = [o[0] for o in outcomes if o[0] is not None]
                    valid = sum(o[2] for o in outcomes) / len(outcomes)
                    text = (
                        f"ratio median {statistics.median(ratios):.4f} max {max(ratios):.4f}, "
                        if ratios
                        else "no solution, "
                    )
                    rows.append(
                        (
                            f"{name}: OMPL {planner_name}, {label}",
                            text + f"solved {len(ratios)}/{len(outcomes)}, valid {valid:.0%}",
                        )
                    )
        report(f"equal budget {budget * 1e3:.0f} ms (3 seeds each)", rows)


def main() -> None:
    load_compiled()
    section_reference()
    section_default()
    section_fleet()
    section_ompl()
    sys.stdout.flush()
    # OMPL's Python bindings report "leaked" objects at interpreter exit; skip that noise.
    os._exit(0)


if __name__ == "__main__":
    main()
