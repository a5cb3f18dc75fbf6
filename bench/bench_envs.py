"""Environment steps per second, single process, each beside its physics alone.

python bench/bench_envs.py

The baseline of each environment is the twin's physics stepping the same bodies as one
environment step does (``TwinWorld.step(substeps)``: pymunk and the wheels' drive on every
substep, no observation, no reward, no safety filter), timed in the same run; an
environment's share is its steps per second over that one's. Bare ``pymunk.Space.step``
alone (no drive) is printed too.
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


def physics_steps_per_second(world, substeps: int, steps: int = 2000) -> tuple[float, float]:
    """(twin physics, bare pymunk) steps per second of an environment's world, ``substeps``
    physics steps to one environment step."""
    started = time.perf_counter()
    for _ in range(steps):
        world.step(substeps)
    twin = steps / (time.perf_counter() - started)
    started = time.perf_counter()
    for _ in range(steps * substeps):
        world.space.step(world.step_s)
    return twin, steps / (time.perf_counter() - started)


def multi_physics(scenario: str) -> tuple[float, float]:
    env = multi_navigate_v0.parallel_env(scenario=scenario, end_on_contact=False)
    env.reset(seed=0)
    return physics_steps_per_second(env.world, env.substeps)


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
    navigate = NavigateEnv()
    navigate.reset(seed=0)
    physics, bare = physics_steps_per_second(navigate.world, navigate.substeps)
    rows = [
        (
            f"Navigate's physics alone ({navigate.substeps} substeps)",
            f"{physics:,.0f} steps/s (bare pymunk {bare:,.0f})",
        )
    ]
    for label, env, steps in (
        ("Navigate, state observations (16 rays), episodes reset as they end", NavigateEnv(), 5000),
        ("Navigate, state observations, no early ends", NavigateEnv(end_on_contact=False), 5000),
        ("Navigate, camera observations (96 x 64)", NavigateEnv(observation="camera"), 1000),
    ):
        rate = steps_per_second(env, steps)
        rows.append((label, f"{rate:,.0f} steps/s = {rate / physics:.2f} of its physics"))
    for agents, scenario, steps in (
        (4, "four_robots", 3000),
        (16, "antipodal_16", 1000),
        (50, "antipodal_50", 300),
    ):
        physics, bare = multi_physics(scenario)
        rows.append(
            (
                f"MultiNavigate {agents} agents' physics alone",
                f"{physics:,.0f} steps/s (bare pymunk {bare:,.0f})",
            )
        )
        for monitor, safety, label in (
            (False, None, "no safety filter"),
            (True, "circle_rules", "the circle rules"),
            (True, "barriers", "the barriers"),
        ):
            rate = multi_steps_per_second(monitor, steps, scenario, safety)
            rows.append(
                (
                    f"MultiNavigate, {agents} agents ({scenario}), {label}",
                    f"{rate:,.0f} steps/s = {rate / physics:.2f} of its physics",
                )
            )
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
