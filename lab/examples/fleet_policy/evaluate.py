"""The exported fleet policy on a scenario's table of FleetNavigate (the fleet's own step, true
poses): the share of robots home without a contact, over seeded episodes. A quick look
before ``arena lab check``, which runs it on the twin through the camera and the lab.

    python -m lab.examples.fleet_policy.evaluate lab/examples/fleet_policy/policy.onnx four_robots
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from envs.fleet.parallel import FleetParallelEnv
from lab.policy import OnnxPolicy


def evaluate(
    model: Path, scenario: str, episodes: int, safety: str | None = "barriers", substeps: int = 8
) -> dict[str, float]:
    """``substeps``: physics steps to a policy step (8: 1/30 s, the lab's tick)."""
    policy = OnnxPolicy.load(model)
    env = FleetParallelEnv(
        layout=scenario, safety=safety, time_limit_s=policy.manifest.time_limit_s, substeps=substeps
    )
    home = clean = robots = 0
    for k in range(episodes):
        observations, _ = env.reset(seed=k)
        finished: dict[str, bool] = {}
        while env.agents:
            agents = list(env.agents)
            actions = policy.actions(np.array([observations[a] for a in agents], dtype=np.float32))
            observations, _, terminated, truncated, infos = env.step(dict(zip(agents, actions, strict=True)))
            for agent in agents:
                if terminated[agent] or truncated[agent]:
                    finished[agent] = bool(infos[agent]["is_success"]) and infos[agent]["contacts"] == 0
        robots += env.n
        home += sum(finished.values())
        clean += int(np.count_nonzero(env._contacts == 0))
    return {"robots": robots, "home_without_contact": home / robots, "without_contact": clean / robots}


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("model", type=Path)
    parser.add_argument("scenario")
    parser.add_argument("--episodes", type=int, default=3)
    parser.add_argument("--substeps", type=int, default=8, help="physics steps to a policy step (8: 30 Hz)")
    args = parser.parse_args(argv)
    print(json.dumps(evaluate(args.model, args.scenario, args.episodes, substeps=args.substeps)))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
