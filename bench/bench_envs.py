"""Environment steps per second, single process, each beside its physics alone.

python bench/bench_envs.py

The baseline of each environment is the twin's physics stepping the same bodies as one
environment step does (``TwinWorld.step(substeps)``: pymunk and the wheels' drive on every
substep, no observation, no reward, no safety filter), timed just before each run of the
environment; an environment's share is its steps per second over that one's, the median of
five such pairs. Bare ``pymunk.Space.step`` alone (no drive, the same bodies, 4 substeps)
is printed too, with the environment's rate over it. The vectorised Navigate's figures are
per sub-environment: its physics steps every table at once.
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
from envs.navigate_vector import NavigateVectorEnv  # noqa: E402


def steps_per_second(env, steps: int) -> float:
    """One run of ``steps`` random actions, episodes reset as they end."""
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (steps, 2)).astype(np.float32)
    env.reset(seed=0)
    started = time.perf_counter()
    for action in actions:
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - started)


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


def vector_steps_per_second(env, steps: int) -> float:
    """Sub-environment steps per second: ``steps`` calls of random actions for every one."""
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (steps, env.num_envs, 2)).astype(np.float32)
    env.reset(seed=0)
    started = time.perf_counter()
    for action in actions:
        env.step(action)
    return steps * env.num_envs / (time.perf_counter() - started)


def multi_steps_per_second(env, steps: int) -> float:
    """Steps of random actions, drawn for the whole table in one call a step (a policy acts
    for every agent at once; a draw per agent timed numpy's call overhead, 3 to 6 us each,
    not the environment), episodes reset as they end."""
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    agents = len(env.possible_agents)
    started = time.perf_counter()
    for _ in range(steps):
        drawn = rng.uniform(-1, 1, (agents, 2)).astype(np.float32)
        env.step(dict(zip(env.agents, drawn, strict=False)))
        if not env.agents:
            env.reset()
    return steps / (time.perf_counter() - started)


def paired(world, substeps: int, run, repeats: int = 5) -> tuple[float, float, float, float]:
    """(environment, twin physics, bare pymunk) steps per second, medians, and the median of
    the environment's share of the physics, each share from a physics run and an environment
    run taken one after the other: a machine whose speed drifts (another job starting) moves
    both of a pair alike."""
    rates, shares, physics, bare = [], [], [], []
    for _ in range(repeats):
        twin, pymunk = physics_steps_per_second(world, substeps)
        rate = run()
        rates.append(rate)
        physics.append(twin)
        bare.append(pymunk)
        shares.append(rate / twin)
    return tuple(statistics.median(x) for x in (rates, physics, bare, shares))  # type: ignore[return-value]


def main() -> None:
    rows = []
    for label, env, steps in (
        ("Navigate, state observations (16 rays), episodes reset as they end", NavigateEnv(), 5000),
        ("Navigate, state observations, no early ends", NavigateEnv(end_on_contact=False), 5000),
        ("Navigate, camera observations (96 x 64)", NavigateEnv(observation="camera"), 1000),
    ):
        physics_env = NavigateEnv()
        physics_env.reset(seed=0)
        rate, physics, bare, share = paired(
            physics_env.world, physics_env.substeps, lambda env=env, steps=steps: steps_per_second(env, steps)
        )
        rows.append(
            (
                label,
                f"{rate:,.0f} steps/s = {share:.2f} of its physics ({physics:,.0f}; bare pymunk "
                f"{bare:,.0f}: {rate / bare:.2f})",
            )
        )
    for num_envs, steps in ((16, 400), (64, 150), (256, 40)):
        physics_env = NavigateVectorEnv(num_envs)
        physics_env.reset(seed=0)
        env = NavigateVectorEnv(num_envs)
        rate, physics, bare, share = paired(
            physics_env.world,
            physics_env.navigate.substeps,
            lambda env=env, steps=steps: vector_steps_per_second(env, steps),
        )
        rows.append(
            (
                f"Navigate, vectorised: {num_envs} on one twin (per sub-environment)",
                f"{rate:,.0f} steps/s = {share / num_envs:.2f} of its physics ({physics * num_envs:,.0f}; "
                f"bare pymunk {bare * num_envs:,.0f}: {rate / (bare * num_envs):.2f})",
            )
        )
    for agents, scenario, steps in (
        (4, "four_robots", 3000),
        (16, "antipodal_16", 1000),
        (50, "antipodal_50", 300),
    ):
        for monitor, safety, label in (
            (False, None, "no safety filter"),
            (True, "circle_rules", "the circle rules"),
            (True, "barriers", "the barriers"),
        ):
            physics_env = multi_navigate_v0.parallel_env(scenario=scenario, end_on_contact=False)
            physics_env.reset(seed=0)
            env = multi_navigate_v0.parallel_env(
                scenario=scenario, end_on_contact=False, monitor=monitor, safety=safety
            )
            rate, physics, bare, share = paired(
                physics_env.world,
                physics_env.substeps,
                lambda env=env, steps=steps: multi_steps_per_second(env, steps),
            )
            rows.append(
                (
                    f"MultiNavigate, {agents} agents ({scenario}), {label}",
                    f"{rate:,.0f} steps/s = {share:.2f} of its physics ({physics:,.0f}; bare "
                    f"pymunk {bare:,.0f}: {rate / bare:.2f})",
                )
            )
    rate, outcomes = success_rate(episodes=100)
    rows.append(
        (
            "expert (planner + IK) on 100 seeded Navigate episodes, 6 random obstacles",
            f"{rate:.0%} reach the goal",
        )
    )
    report("environments, single process (medians of 5 pairs of runs)", rows)


if __name__ == "__main__":
    main()
