"""One policy for every robot (parameter sharing), trained with PPO on FleetNavigate-v0 and
exported for the lab: ``policy.onnx`` and its manifest ``policy.toml``.

    pip install -e .[train]                       # onnx, to write the model
    nice python -m lab.examples.fleet_policy.train --minutes 28
    arena lab check lab/examples/fleet_policy/policy.onnx four_robots --safety barriers
    arena lab check lab/examples/fleet_policy/policy.onnx antipodal_16 --safety barriers

The robots see what MultiNavigate's see (the manifest says ``FleetNavigate-v0``, which the lab
builds as MultiNavigate's, its rays seeing the other robots): the goal's distance and
bearing, their speeds, the time left and 16 range readings. Training runs with the barrier
certificates on, as the lab's check does, at the lab's tick (30 Hz), on two kinds of table
at once: tables of 4 robots among 6 random obstacles, and tables of 16 robots, half of
their episodes an antipodal swap on a ring of random radius, half random among 2
obstacles. Neither ``four_robots`` nor ``antipodal_16`` is among them as such. The export
is the policy's mean action.

The curve (``training.csv`` beside the model): per iteration, the environment steps so far,
the wall time, and of the episodes that ended in it, the share home, the share that touched
something, and the mean return.
"""

from __future__ import annotations

import argparse
import csv
import os
import sys
import time
from pathlib import Path

# one BLAS thread: the batches are a few thousand rows of 64, and more threads only contend
# for the cores the environment steps on (set before numpy loads its BLAS)
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from envs.fleet.vector import FleetNavigateVectorEnv  # noqa: E402
from lab.examples.fleet_policy.ppo import Adam, Policy, advantages, ppo_gradients  # noqa: E402
from lab.policy import PolicyManifest, manifest_path  # noqa: E402

HERE = Path(__file__).parent
TIME_LIMIT_S = 60.0
"""The training tables' minute, which the observation's time left counts down: the lab
check's episode length."""
SUBSTEPS = 8
"""Physics steps to an environment step: 1/30 s, the lab's control tick (a camera frame)."""
GAMMA, LAMBDA = 0.995, 0.95
"""A horizon of about 200 steps (7 s): a robot must look past the detour round an obstacle."""


def make_envs() -> list[FleetNavigateVectorEnv]:
    """Tables of 4 robots among 6 random obstacles, and tables of 16 (half of their episodes
    an antipodal swap), 128 robots of each, barriers on, stepped at the lab's tick."""
    return [
        FleetNavigateVectorEnv(
            128,
            robots_per_table=4,
            layout="random",
            random_obstacles=6,
            safety="barriers",
            time_limit_s=TIME_LIMIT_S,
            substeps=SUBSTEPS,
        ),
        FleetNavigateVectorEnv(
            128,
            robots_per_table=16,
            layout="mixed",
            random_obstacles=2,
            safety="barriers",
            time_limit_s=TIME_LIMIT_S,
            substeps=SUBSTEPS,
        ),
    ]


def train(
    minutes: float, seed: int, out: Path, horizon: int = 64, epochs: int = 3, minibatch: int = 4096
) -> Path:
    rng = np.random.default_rng(seed)
    envs = make_envs()
    n = sum(env.num_envs for env in envs)
    obs = np.concatenate([env.reset(seed=seed + k)[0] for k, env in enumerate(envs)])
    size = obs.shape[1]
    policy = Policy.build(size, 2, rng)
    actor_opt = Adam([*policy.actor.parameters(), policy.log_std])
    critic_opt = Adam(policy.critic.parameters(), lr=1e-3)
    restarted = np.zeros(n, bool)
    returns_so_far = np.zeros(n)
    curve = []
    started = time.perf_counter()
    total_steps = 0
    iteration = 0
    while time.perf_counter() - started < minutes * 60:
        iteration += 1
        buf_obs = np.zeros((horizon, n, size))
        buf_act = np.zeros((horizon, n, 2))
        buf_logp = np.zeros((horizon, n))
        buf_val = np.zeros((horizon, n))
        buf_rew = np.zeros((horizon, n))
        buf_end = np.zeros((horizon, n))
        buf_use = np.zeros((horizon, n), bool)
        home = touched = ended = 0
        episode_returns = []
        for t in range(horizon):
            actions, logp, values = policy.act(obs, rng)
            buf_obs[t], buf_act[t], buf_logp[t], buf_val[t] = obs, actions, logp, values
            buf_use[t] = ~restarted  # a restarting robot's action is not taken
            parts = []
            start = 0
            for env in envs:
                parts.append(env.step(actions[start : start + env.num_envs]))
                start += env.num_envs
            next_obs = np.concatenate([p[0] for p in parts])
            rewards = np.concatenate([p[1] for p in parts])
            terminated = np.concatenate([p[2] for p in parts])
            truncated = np.concatenate([p[3] for p in parts])
            success = np.concatenate([p[4]["is_success"] for p in parts])
            contacts = np.concatenate([p[4]["contacts"] for p in parts])
            done = terminated | truncated
            # a truncated episode would go on: its value stands in for the rest
            rewards = rewards + GAMMA * np.where(truncated, policy.value(next_obs), 0.0)
            buf_rew[t], buf_end[t] = rewards, done
            returns_so_far += np.where(restarted, 0.0, rewards)
            home += int(np.sum(done & success))
            touched += int(np.sum(done & (contacts > 0)))
            ended += int(np.sum(done))
            episode_returns += list(returns_so_far[done])
            returns_so_far[done] = 0.0
            restarted = done
            obs = next_obs
        total_steps += horizon * n
        adv = advantages(buf_rew, buf_val, policy.value(obs), buf_end, GAMMA, LAMBDA)
        targets = adv + buf_val
        use = buf_use.reshape(-1)
        flat = {
            "obs": buf_obs.reshape(-1, size)[use],
            "act": buf_act.reshape(-1, 2)[use],
            "logp": buf_logp.reshape(-1)[use],
            "adv": adv.reshape(-1)[use],
            "ret": targets.reshape(-1)[use],
        }
        flat["adv"] = (flat["adv"] - flat["adv"].mean()) / (flat["adv"].std() + 1e-8)
        rows = len(flat["obs"])
        for _ in range(epochs):
            order = rng.permutation(rows)
            for begin in range(0, rows, minibatch):
                pick = order[begin : begin + minibatch]
                actor_grads, critic_grads, losses = ppo_gradients(
                    policy,
                    flat["obs"][pick],
                    flat["act"][pick],
                    flat["logp"][pick],
                    flat["adv"][pick],
                    flat["ret"][pick],
                )
                actor_opt.step(actor_grads)
                critic_opt.step(critic_grads)
        row = {
            "iteration": iteration,
            "env_steps": total_steps,
            "wall_s": round(time.perf_counter() - started, 1),
            "episodes": ended,
            "home_share": round(home / max(ended, 1), 4),
            "contact_share": round(touched / max(ended, 1), 4),
            "mean_return": round(float(np.mean(episode_returns)) if episode_returns else 0.0, 3),
            "log_std": round(float(policy.log_std.mean()), 3),
        }
        curve.append(row)
        if iteration % 10 == 1:
            print(" ".join(f"{k}={v}" for k, v in row.items()), flush=True)
            export(policy, envs[0], out)  # a usable model all along
            write_curve(curve, out / "training.csv")
    write_curve(curve, out / "training.csv")
    return export(policy, envs[0], out)


def write_curve(curve: list[dict], path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(curve[0]))
        writer.writeheader()
        writer.writerows(curve)


def export(policy: Policy, env: FleetNavigateVectorEnv, out: Path) -> Path:
    """``out/policy.onnx`` (the mean action of a batch of observations) and its manifest."""
    import onnx
    from onnx import TensorProto, helper, numpy_helper

    out.mkdir(parents=True, exist_ok=True)
    actor = policy.actor
    nodes, initializers, last = [], [], "obs"
    for k, (w, b) in enumerate(zip(actor.weights, actor.biases, strict=True)):
        initializers += [
            numpy_helper.from_array(w.astype(np.float32), f"w{k}"),
            numpy_helper.from_array(b.astype(np.float32), f"b{k}"),
        ]
        nodes.append(helper.make_node("Gemm", [last, f"w{k}", f"b{k}"], [f"z{k}"]))
        last = f"z{k}"
        if k < len(actor.weights) - 1:
            nodes.append(helper.make_node("Tanh", [last], [f"h{k}"]))
            last = f"h{k}"
    nodes.append(helper.make_node("Identity", [last], ["action"]))
    width = actor.weights[0].shape[0]
    graph = helper.make_graph(
        nodes,
        "fleet_policy",
        [helper.make_tensor_value_info("obs", TensorProto.FLOAT, ["batch", width])],
        [helper.make_tensor_value_info("action", TensorProto.FLOAT, ["batch", 2])],
        initializers,
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    onnx.checker.check_model(model)
    path = out / "policy.onnx"
    onnx.save(model, str(path))
    manifest = PolicyManifest(
        env="FleetNavigate-v0",
        n_rays=env.model.n_rays,
        max_range_m=env.model.max_range_m,
        time_limit_s=TIME_LIMIT_S,
    )
    manifest_path(path).write_text(manifest.dumps())
    return path


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--minutes", type=float, default=25.0, help="wall time to train for")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--out", type=Path, default=HERE, help="folder of policy.onnx, policy.toml and the curve"
    )
    args = parser.parse_args(argv)
    if args.minutes <= 0:
        parser.error("--minutes must be positive")
    path = train(args.minutes, args.seed, args.out)
    print(f"wrote {path} and {manifest_path(path).name}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
