"""FleetNavigate's robot-steps per second, barriers on, beside the kinematic floor; MultiNavigate
beside bare pymunk.

python bench/bench_fleet.py [--steps 200]

The floor is a bare numpy unicycle step of the same batch (the same tables of the same
robots): x, y and heading moved by (v, w), then every pair of robots of a table's distance
checked against two robot radii; no contacts, rays, observations, rewards or safety. It is
timed just before each run of the environment, and the environment's share of it is the
median of five such pairs (a machine whose speed drifts moves both runs of a pair alike).
1,024 robots in all: 256 tables of 4, 64 of 16, and 20 tables of 50 (1,000 robots: 1,024 is
no multiple of 50). The environment runs random actions (the same every run), robots
respawning as their episodes end, tables restarting when their minute is up.

MultiNavigate steps four robots of ``four_robots`` on the pymunk twin; its baseline is
bare ``pymunk.Space.step`` on the same bodies (4 substeps to one environment step), as in
bench/bench_envs.py.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from common import report  # noqa: E402

if TYPE_CHECKING:  # the floor alone is imported by bench/peers, in a venv without the project
    from envs.fleet.vector import FleetNavigateVectorEnv

REPEATS = 5


def floor_robot_steps_per_second(tables: int, robots: int, steps: int) -> float:
    """The kinematic floor: a numpy unicycle step and every table's all-pairs distances."""
    rng = np.random.default_rng(0)
    x = rng.uniform(0.0, 1.2, (tables, robots))
    y = rng.uniform(0.0, 0.8, (tables, robots))
    heading = rng.uniform(-np.pi, np.pi, (tables, robots))
    v, w = rng.uniform(-0.25, 0.25, (tables, robots)), rng.uniform(-10, 10, (tables, robots))
    dt, reach = 1 / 60, 2 * 0.06 * np.sqrt(0.5)
    touching = 0
    started = time.perf_counter()
    for _ in range(steps):
        x += v * np.cos(heading) * dt
        y += v * np.sin(heading) * dt
        heading += w * dt
        dx = x[:, :, None] - x[:, None, :]
        dy = y[:, :, None] - y[:, None, :]
        touching += int(np.count_nonzero(dx * dx + dy * dy < reach * reach))
    elapsed = time.perf_counter() - started
    assert touching >= tables * robots * steps  # every robot meets itself: the check ran
    return tables * robots * steps / elapsed


def fleet_robot_steps_per_second(env: FleetNavigateVectorEnv, steps: int) -> float:
    actions = np.random.default_rng(0).uniform(-1, 1, (steps, env.num_envs, 2))
    env.reset(seed=0)
    env.step(actions[0])
    started = time.perf_counter()
    for action in actions:
        env.step(action)
    return steps * env.num_envs / (time.perf_counter() - started)


def paired(tables: int, robots: int, env: FleetNavigateVectorEnv, steps: int) -> tuple[float, float, float]:
    rates, floors, shares = [], [], []
    for _ in range(REPEATS):
        floor = floor_robot_steps_per_second(tables, robots, steps)
        rate = fleet_robot_steps_per_second(env, steps)
        rates.append(rate)
        floors.append(floor)
        shares.append(rate / floor)
    return statistics.median(rates), statistics.median(floors), statistics.median(shares)


def multinavigate(steps: int, safety: str | None) -> tuple[float, float, float]:
    """MultiNavigate's steps per second, bare pymunk's on its bodies, and the share (medians
    of pairs)."""
    from envs import multi_navigate_v0

    rates, bares, shares = [], [], []
    rng = np.random.default_rng(0)
    for _ in range(REPEATS):
        env = multi_navigate_v0.parallel_env(
            scenario="four_robots", end_on_contact=False, monitor=safety is not None, safety=safety
        )
        env.reset(seed=0)
        world = env.world
        started = time.perf_counter()
        for _ in range(steps * env.substeps):
            world.space.step(world.step_s)
        bare = steps / (time.perf_counter() - started)
        env.reset(seed=0)
        started = time.perf_counter()
        for _ in range(steps):
            env.step({agent: rng.uniform(-1, 1, 2).astype(np.float32) for agent in env.agents})
            if not env.agents:
                env.reset()
        rate = steps / (time.perf_counter() - started)
        rates.append(rate)
        bares.append(bare)
        shares.append(rate / bare)
    return statistics.median(rates), statistics.median(bares), statistics.median(shares)


def main(argv: list[str]) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--steps", type=int, default=200, help="environment steps a run")
    args = parser.parse_args(argv)
    from envs.fleet.vector import FleetNavigateVectorEnv

    rows = []
    for robots, tables in ((4, 256), (16, 64), (50, 20)):
        for safety in ("barriers", None):
            env = FleetNavigateVectorEnv(tables * robots, robots_per_table=robots, safety=safety)
            rate, floor, share = paired(tables, robots, env, args.steps)
            rows.append(
                (
                    f"FleetNavigate, {tables} tables of {robots} ({tables * robots} robots), "
                    f"{safety or 'no safety filter'}",
                    f"{rate:,.0f} robot-steps/s = {share:.3f} of the floor ({floor:,.0f})",
                )
            )
    for safety in (None, "barriers"):
        rate, bare, share = multinavigate(args.steps * 5, safety)
        rows.append(
            (
                f"MultiNavigate (pymunk), four_robots, {safety or 'no safety filter'}",
                f"{rate:,.0f} steps/s = {4 * rate:,.0f} robot-steps/s = {share:.2f} of bare pymunk "
                f"({bare:,.0f})",
            )
        )
    report(f"FleetNavigate and MultiNavigate, single process (medians of {REPEATS} pairs of runs)", rows)


if __name__ == "__main__":
    main(sys.argv[1:])
