"""From training to the table: a PPO policy on Navigate-v0 (Stable-Baselines3), exported to ONNX
with its manifest, and the export checked against the training framework's own actions.

    pip install stable-baselines3 onnx onnxscript    # torch comes with stable-baselines3
    python -m lab.examples.train_navigate --steps 300000 --out policies/
    arena lab check policies/navigate.onnx geometric
    arena lab submit policies/navigate.onnx geometric --server http://lab:8100 --token ...

The policy sees what the lab will build for it on the table (:mod:`lab.policy`): the goal's
distance and bearing, its own speeds, the time left and 16 range readings; its actions are
(v, w) as fractions of the robot's limits. The export is the policy's deterministic action
(the Gaussian's mean, clipped as both SB3 and the lab clip it).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from envs.navigate import NavigateEnv
from lab.policy import OnnxPolicy, PolicyManifest, manifest_path


def make_env(seed: int = 0) -> NavigateEnv:
    """The training environment: the geometric scenario's obstacles, a random start and goal
    each episode."""
    env = NavigateEnv(scenario="geometric", random_start_goal=True, time_limit_s=20.0)
    env.reset(seed=seed)
    return env


def train(steps: int, seed: int) -> Any:
    from stable_baselines3 import PPO

    model = PPO(
        "MlpPolicy",
        make_env(seed),
        n_steps=2048,
        batch_size=256,
        gae_lambda=0.95,
        gamma=0.995,
        ent_coef=0.0,
        learning_rate=3e-4,
        policy_kwargs={"net_arch": [64, 64]},
        seed=seed,
        verbose=0,
        device="cpu",
    )
    return model.learn(total_timesteps=steps)


def export(model: Any, env: NavigateEnv, path: Path) -> Path:
    """``path`` (.onnx) and its manifest beside it; the graph's input is (batch, 6 + rays)."""
    import torch

    class Deterministic(torch.nn.Module):
        def __init__(self, policy: Any) -> None:
            super().__init__()
            self.policy = policy

        def forward(self, obs: torch.Tensor) -> torch.Tensor:
            features = self.policy.extract_features(obs, self.policy.pi_features_extractor)
            return self.policy.action_net(self.policy.mlp_extractor.forward_actor(features))

    path.parent.mkdir(parents=True, exist_ok=True)
    sample = torch.zeros((1, PolicyManifest.for_env(env).observation_size), dtype=torch.float32)
    torch.onnx.export(
        Deterministic(model.policy).eval(),
        (sample,),
        str(path),
        input_names=["obs"],
        output_names=["action"],
        dynamic_shapes=({0: torch.export.Dim("batch")},),
        external_data=False,  # one file: the lab takes the model and its manifest, nothing else
        verbose=False,
    )
    manifest_path(path).write_text(PolicyManifest.for_env(env).dumps())
    return path


def record(model: Any, episodes: int, seed: int) -> tuple[np.ndarray, float]:
    """The observations of ``episodes`` evaluation episodes (the policy driving, deterministic)
    and the share of them that reached the goal."""
    env = make_env(seed)
    seen, reached = [], 0
    for k in range(episodes):
        obs, _ = env.reset(seed=seed + k)
        while True:
            seen.append(obs)
            action, _ = model.predict(obs, deterministic=True)
            obs, _, terminated, truncated, info = env.step(action)
            if terminated or truncated:
                reached += bool(info["is_success"])
                break
    return np.asarray(seen, dtype=np.float32), reached / episodes


def compare(model: Any, path: Path, observations: np.ndarray) -> dict[str, float]:
    """The largest difference between SB3's actions and the exported model's on the same
    observations, and each one's time per call for one observation [µs]."""
    expected, _ = model.predict(observations, deterministic=True)
    policy = OnnxPolicy.load(path)
    got = policy.actions(observations)
    one = observations[:1]
    timings = {}
    for name, act in (
        ("sb3", lambda: model.predict(one, deterministic=True)),
        ("onnx", lambda: policy.actions(one)),
    ):
        act()
        started = time.perf_counter()
        for _ in range(1000):
            act()
        timings[f"{name}_us_per_call"] = (time.perf_counter() - started) * 1e3
    return {
        "max_abs_difference": float(np.max(np.abs(got - expected))),
        "observations": len(observations),
        **timings,
    }


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--steps", type=int, default=300_000, help="PPO's environment steps")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--episodes", type=int, default=20, help="evaluation episodes (recorded)")
    parser.add_argument("--out", type=Path, default=Path("policies"))
    args = parser.parse_args(argv)
    started = time.perf_counter()
    model = train(args.steps, args.seed)
    trained_s = time.perf_counter() - started
    model.save(args.out / "navigate_sb3.zip")
    path = export(model, make_env(), args.out / "navigate.onnx")
    observations, success = record(model, args.episodes, seed=10_000 + args.seed)
    report = {
        "model": str(path),
        "steps": args.steps,
        "train_s": trained_s,
        "success_rate": success,
        **compare(model, path, observations),
    }
    print(json.dumps(report, indent=2))
    return 0 if report["max_abs_difference"] <= 1e-5 and report["observations"] >= 1000 else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
