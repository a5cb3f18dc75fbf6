"""The fleet bench's peers on this CPU: VMAS's navigation scenario (with its lidar) and
JaxRobotarium's navigation (with its barrier certificates), robot-steps per second at 4,
16 and 50 robots a world and about 1,024 robots in all, beside the numpy kinematic floor of
bench/bench_fleet.py timed in the same run.

    sh bench/peers/setup.sh /tmp/microbot-arena-peers
    /tmp/microbot-arena-peers/bin/python bench/peers/bench_peers.py

Runs in the peers' venv (never the project's): each peer that does not import, or cannot
set up a world of that many robots, is reported with the reason.
"""

from __future__ import annotations

import sys
import time
import traceback
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent.parent))
from bench_fleet import floor_robot_steps_per_second  # noqa: E402

SIZES = ((4, 256), (16, 64), (50, 20))
STEPS = 50


def vmas_rate(robots: int, worlds: int) -> float:
    import torch
    import vmas

    torch.set_num_threads(1)
    env = vmas.make_env(
        scenario="navigation",
        num_envs=worlds,
        device="cpu",
        continuous_actions=True,
        seed=0,
        n_agents=robots,
    )
    env.reset()
    actions = [torch.rand(worlds, 2) * 2 - 1 for _ in range(robots)]
    env.step(actions)
    started = time.perf_counter()
    for _ in range(STEPS):
        env.step(actions)
    return worlds * robots * STEPS / (time.perf_counter() - started)


def jaxrobotarium_rate(robots: int, worlds: int) -> float:
    import jax
    import jax.numpy as jnp
    from jaxrobotarium.scenarios.navigation import Navigation

    env = Navigation(
        robots,
        max_steps=10_000,
        action_type="Continuous",
        controller={"controller": None, "barrier_fn": "robust_barriers"},
        robotarium={"number_of_robots": robots},
    )
    keys = jax.random.split(jax.random.PRNGKey(0), worlds)
    obs, state = jax.vmap(env.reset)(keys)
    actions = {agent: jnp.zeros((worlds, 2)) for agent in env.agents}
    step = jax.jit(jax.vmap(env.step_env))
    out = step(keys, state, actions)
    jax.block_until_ready(out)
    started = time.perf_counter()
    for _ in range(STEPS):
        out = step(keys, state, actions)
        state = out[1]
    jax.block_until_ready(out)
    return worlds * robots * STEPS / (time.perf_counter() - started)


def main() -> None:
    for name, rate in (
        ("VMAS navigation (lidar)", vmas_rate),
        ("JaxRobotarium navigation (barriers)", jaxrobotarium_rate),
    ):
        for robots, worlds in SIZES:
            floor = floor_robot_steps_per_second(worlds, robots, STEPS)
            try:
                value = rate(robots, worlds)
                print(
                    f"{name}, {worlds} worlds of {robots}: {value:,.0f} robot-steps/s = "
                    f"{value / floor:.3f} of the floor ({floor:,.0f})"
                )
            except Exception as exc:  # a peer's own failure is the figure: it says why
                last = traceback.format_exception_only(type(exc), exc)[-1].strip()
                print(f"{name}, {worlds} worlds of {robots}: did not run: {last}")


if __name__ == "__main__":
    main()
