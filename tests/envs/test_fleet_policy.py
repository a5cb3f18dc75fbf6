"""The fleet policy's trainer: PPO's gradients against finite differences, GAE in closed form,
and the export against the numpy policy's mean action as the lab runs it."""

from __future__ import annotations

import numpy as np
import pytest

from lab.examples.fleet_policy.ppo import Mlp, Policy, advantages, log_prob, ppo_gradients


def surrogate(policy: Policy, obs, actions, old, adv, returns, clip=0.2, value_coef=0.5) -> float:
    mean, _ = policy.actor.forward(obs)
    ratio = np.exp(log_prob(actions, mean, policy.log_std) - old)
    loss = -np.minimum(ratio * adv, np.clip(ratio, 1 - clip, 1 + clip) * adv).mean()
    value = policy.critic.forward(obs)[0][:, 0]
    return float(loss + value_coef * ((value - returns) ** 2).mean())


def test_the_gradients_are_the_losses_own():
    rng = np.random.default_rng(0)
    policy = Policy.build(5, 2, rng, hidden=8)
    obs = rng.uniform(-1, 1, (32, 5))
    actions, old, _ = policy.act(obs, rng)
    old = old + rng.normal(0, 0.1, 32)  # some ratios off 1, a few past the clip
    adv, returns = rng.standard_normal(32), rng.standard_normal(32)
    actor_grads, critic_grads, _ = ppo_gradients(policy, obs, actions, old, adv, returns)
    parameters = [*policy.actor.parameters(), policy.log_std, *policy.critic.parameters()]
    grads = [*actor_grads, *critic_grads]
    for parameter, grad in zip(parameters, grads, strict=True):
        flat, expected = parameter.reshape(-1), grad.reshape(-1)
        for k in rng.choice(flat.size, size=min(4, flat.size), replace=False):
            kept = flat[k]
            flat[k] = kept + 1e-6
            up = surrogate(policy, obs, actions, old, adv, returns)
            flat[k] = kept - 1e-6
            down = surrogate(policy, obs, actions, old, adv, returns)
            flat[k] = kept
            assert (up - down) / 2e-6 == pytest.approx(expected[k], rel=1e-4, abs=1e-7)


def test_gae_is_the_discounted_sum_of_td_errors_cut_at_an_end():
    rewards = np.array([[1.0], [0.0], [2.0]])
    values = np.array([[0.5], [0.2], [0.1]])
    ends = np.array([[0.0], [1.0], [0.0]])
    out = advantages(rewards, values, np.array([0.3]), ends, gamma=0.9, lam=0.5)
    d2 = 2.0 + 0.9 * 0.3 - 0.1
    d1 = 0.0 - 0.2  # the episode ended: no value after it
    d0 = 1.0 + 0.9 * 0.2 - 0.5
    np.testing.assert_allclose(out[:, 0], [d0 + 0.45 * d1, d1, d2])


def test_the_exported_model_gives_the_policys_mean_in_the_lab(tmp_path):
    pytest.importorskip("onnx")
    from envs.fleet.vector import FleetNavigateVectorEnv
    from lab.examples.fleet_policy.train import export
    from lab.policy import OnnxPolicy, PolicyManifest

    rng = np.random.default_rng(1)
    policy = Policy.build(22, 2, rng)
    policy.actor = Mlp.build([22, 64, 64, 2], rng)  # a mean far from zero, to compare
    path = export(policy, FleetNavigateVectorEnv(4, robots_per_table=4, safety=None), tmp_path)
    manifest = PolicyManifest.beside(path)
    assert manifest.env == "FleetNavigate-v0" and manifest.sees_robots and manifest.time_limit_s == 60.0
    assert PolicyManifest.for_env(FleetNavigateVectorEnv(4, robots_per_table=4)).env == "FleetNavigate-v0"
    obs = rng.uniform(-1, 1, (10, 22)).astype(np.float32)
    mean = policy.actor.forward(obs.astype(np.float64))[0]
    np.testing.assert_allclose(OnnxPolicy.load(path).actions(obs), np.clip(mean, -1, 1), atol=1e-5)
