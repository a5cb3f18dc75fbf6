"""Environment steps per second, single process.

python bench/bench_envs.py
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from common import report  # noqa: E402

from envs import multi_navigate_v0  # noqa: E402
from envs.expert import success_rate  # noqa: E402
from envs.navigate import NavigateEnv  # noqa: E402


def steps_per_second(env, steps: int, repeats: int = 3) -> float:
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (steps, 2)).astype(np.float32)
    rates = []
    for _ in range(repeats):
        env.reset(seed=0)
        started = time.perf_counter()
        for action in actions:
            _, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                env.reset()
        rates.append(steps / (time.perf_counter() - started))
    return statistics.median(rates)


def multi_steps_per_second(
    monitor: bool, steps: int = 3000, scenario: str = "four_robots", safety: str | None = None
) -> float:
    env = multi_navigate_v0.parallel_env(
        scenario=scenario, end_on_contact=False, monitor=monitor, safety=safety
    )
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    started = time.perf_counter()
    for _ in range(steps):
        env.step({agent: rng.uniform(-1, 1, 2).astype(np.float32) for agent in env.agents})
        if not env.agents:
            env.reset()
    return steps / (time.perf_counter() - started)


def main() -> None:
    rows = [
        (
            "Navigate, state observations (16 rays), episodes reset as they end",
            f"{steps_per_second(NavigateEnv(), 5000):,.0f} steps/s",
        ),
        (
            "Navigate, state observations, no early ends",
            f"{steps_per_second(NavigateEnv(end_on_contact=False), 5000):,.0f} steps/s",
        ),
        (
            "Navigate, camera observations (96 x 64)",
            f"{steps_per_second(NavigateEnv(observation='camera'), 600):,.0f} steps/s",
        ),
    ]
    rows.append(
        ("MultiNavigate, 4 agents, state observations", f"{multi_steps_per_second(False):,.0f} steps/s")
    )
    rows.append(
        (
            "MultiNavigate, 4 agents, collision monitor in the loop",
            f"{multi_steps_per_second(True):,.0f} steps/s",
        )
    )
    for monitor, safety, label in (
        (False, None, "no safety filter"),
        (True, "circle_rules", "the circle rules"),
        (True, "barriers", "the barriers"),
    ):
        rate16 = multi_steps_per_second(monitor, 1000, "antipodal_16", safety)
        rows.append((f"MultiNavigate, 16 agents (antipodal_16), {label}", f"{rate16:,.0f} steps/s"))
    rate, outcomes = success_rate(episodes=100)
    rows.append(
        (
            "expert (planner + IK) on 100 seeded Navigate episodes, 6 random obstacles",
            f"{rate:.0%} reach the goal",
        )
    )
    report("environments, single process (median of 3)", rows)


if __name__ == "__main__":
    main()
