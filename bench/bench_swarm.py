"""The antipodal swap at 16, 50 and 100 robots, per safety mode, on the twin.

    python bench/bench_swarm.py [--sizes 16 50 100] [--modes circle_rules barriers]
                                [--duration S] [--camera-s S] [--seed N]

Each cell runs ``antipodal_<N>`` truth-fed (the heading PID, as ``arena run`` does) and
prints the share of robots home and when the last of them arrived, the twin's contacts, the filter's
deadlocks broken, how much it changed the commands on average (|v - v_wished|,
|w - w_wished| over robot-steps asked to move), the fleet's planning time and the loop's
real-time factor. Then, per size, the loop's real-time factor camera-fed (every frame
rendered and perceived) over the first ``--camera-s`` seconds, beside truth-fed over the
same stretch. Baseline in the same run: bare pymunk stepping the same robots' bodies at
the twin's 240 Hz (no contacts, no stack), as simulated seconds per wall second.
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from common import report  # noqa: E402

from stack.config import load_config  # noqa: E402
from twin.runs import twin_mission  # noqa: E402
from twin.settings import twin_settings  # noqa: E402


def bare_pymunk_rtf(n: int, sim_s: float = 5.0) -> float:
    """Simulated seconds per wall second of pymunk alone stepping n box bodies at 240 Hz."""
    import pymunk

    config = load_config(f"antipodal_{n}")
    space = pymunk.Space()
    size = config.robot.body_size_m
    for robot in config.scenario.robots:
        mass = twin_settings(config).robot.mass_kg
        body = pymunk.Body(mass, pymunk.moment_for_box(mass, (size, size)))
        body.position = robot.start_xy_m
        body.velocity = (0.01, 0.0)
        space.add(body, pymunk.Poly.create_box(body, (size, size)))
    step = twin_settings(config).physics.step_s
    steps = int(sim_s / step)
    started = time.perf_counter()
    for _ in range(steps):
        space.step(step)
    return steps * step / (time.perf_counter() - started)


def swap(n: int, mode: str, feedback: str, duration_s: float, seed: int) -> dict[str, float]:
    config = load_config(f"antipodal_{n}")
    config = config.model_copy(update={"safety": config.safety.model_copy(update={"filter": mode})})
    twin, mission = twin_mission(config, feedback=feedback, seed=seed)
    try:
        mission.survey()
        started = time.perf_counter()
        mission.commands.plan_all()
        planning_s = time.perf_counter() - started
        mission.commands.start_all()
        started = time.perf_counter()
        result = mission.run(duration_s)
        wall = time.perf_counter() - started
        robots = result.robots.values()
        arrivals = [r.time_to_goal_s for r in robots if r.reached and r.time_to_goal_s is not None]
        counts = mission.snapshot().safety_counts
        return {
            "home": sum(r.reached for r in robots) / n,
            "last_arrival_s": max(arrivals, default=float("nan")),
            "contacts": len(twin.world.contacts),
            "deadlocks": counts.get("deadlocks_broken", 0),
            "dv": counts["mean_change_v_m_s"],
            "dw": counts["mean_change_w_rad_s"],
            "planning_s": planning_s,
            "rtf": result.duration_s / wall,
        }
    finally:
        mission.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[16, 50, 100])
    parser.add_argument("--modes", nargs="+", default=["circle_rules", "barriers"])
    parser.add_argument("--duration", type=float, default=300.0)
    parser.add_argument("--camera-s", type=float, default=10.0)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    logging.disable(logging.WARNING)
    for n in args.sizes:
        rows = [("bare pymunk, the same bodies, 240 Hz", f"{bare_pymunk_rtf(n):,.0f}x real time")]
        for mode in args.modes:
            cell = swap(n, mode, "truth", args.duration, args.seed)
            rows.append(
                (
                    f"{mode}, truth-fed, {args.duration:.0f} s",
                    f"{cell['home']:.0%} home (the last at {cell['last_arrival_s']:.0f} s), "
                    f"{cell['contacts']} contacts, {cell['deadlocks']:.0f} deadlocks broken, "
                    f"mean |dv| {cell['dv'] * 1000:.1f} mm/s |dw| {cell['dw']:.2f} rad/s, "
                    f"planning {cell['planning_s']:.1f} s, loop {cell['rtf']:.1f}x real time",
                )
            )
        truth = swap(n, "barriers", "truth", args.camera_s, args.seed)
        camera = swap(n, "barriers", "camera", args.camera_s, args.seed)
        rows.append(
            (
                f"barriers, first {args.camera_s:.0f} s",
                f"loop {truth['rtf']:.1f}x real time truth-fed, {camera['rtf']:.2f}x camera-fed "
                f"({camera['contacts']} contacts)",
            )
        )
        report(f"antipodal_{n} (seed {args.seed})", rows)


if __name__ == "__main__":
    main()
