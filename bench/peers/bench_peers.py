"""The fleet bench's peers on this CPU: VMAS's navigation scenario (with its lidar) and
JaxRobotarium's navigation (with its barrier certificates), robot-steps per second at 4,
16 and 50 robots a world and about 1,024 robots in all, beside the numpy kinematic floor of
bench/bench_fleet.py timed in the same run.

    sh bench/peers/setup.sh /tmp/microbot-arena-peers
    /tmp/microbot-arena-peers/bin/python bench/peers/bench_peers.py

Runs in the peers' venv (never the project's), each peer and size in a process of its own:
one that does not import, cannot set up a world of that many robots or does not within
``TIMEOUT_S``, is reported with the reason. JaxRobotarium's simulator does not package its
``rps_jax.utilities``: run with ``PYTHONPATH`` at its checkout.
"""

from __future__ import annotations

import subprocess
import sys
import time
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


PEERS = {
    "vmas": ("VMAS navigation (lidar)", vmas_rate),
    "jaxrobotarium": ("JaxRobotarium navigation (barriers)", jaxrobotarium_rate),
}
TIMEOUT_S = 300
"""A peer that has not set its world up and stepped it by then is reported as not done."""


def one(peer: str, robots: int, worlds: int) -> None:
    """One peer at one size, in a process of its own (a peer may hang setting a world up)."""
    name, rate = PEERS[peer]
    floor = floor_robot_steps_per_second(worlds, robots, STEPS)
    try:
        value = rate(robots, worlds)
    except Exception as exc:  # a peer's own failure is the figure: it says why
        why = f"{type(exc).__name__}: {str(exc).splitlines()[0]}"
        print(f"{name}, {worlds} worlds of {robots}: did not run: {why}")
        return
    print(
        f"{name}, {worlds} worlds of {robots}: {value:,.0f} robot-steps/s = "
        f"{value / floor:.3f} of the floor ({floor:,.0f})"
    )


def main(argv: list[str]) -> None:
    if argv[:1] == ["--one"]:
        one(argv[1], int(argv[2]), int(argv[3]))
        return
    for peer, (name, _) in PEERS.items():
        for robots, worlds in SIZES:
            command = [sys.executable, __file__, "--one", peer, str(robots), str(worlds)]
            try:
                done = subprocess.run(command, capture_output=True, text=True, timeout=TIMEOUT_S)
                lines = done.stdout.strip().splitlines()
                print(
                    lines[-1]
                    if lines
                    else f"{name}, {worlds} worlds of {robots}: {done.stderr.strip()[-300:]}"
                )
            except subprocess.TimeoutExpired:
                print(f"{name}, {worlds} worlds of {robots}: not set up and stepped within {TIMEOUT_S} s")


if __name__ == "__main__":
    main(sys.argv[1:])
