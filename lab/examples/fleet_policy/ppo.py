"""A small PPO in numpy (Schulman et al. 2017, "Proximal Policy Optimization Algorithms";
the clipped objective, generalised advantage estimation, Adam): a tanh MLP for the Gaussian
policy's mean with a learned log standard deviation, another for the value.

numpy rather than torch: the networks are two layers of 64, the batches a few thousand
rows, and the environment is the cost (a torch install is a gigabyte the project would
carry for a loop this size); every gradient below is written out and checked against
finite differences in the tests.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Mlp:
    """``x -> tanh(x W0 + b0) -> ... -> x Wk + bk``; weights (in, out)."""

    weights: list[np.ndarray]
    biases: list[np.ndarray]

    @classmethod
    def build(cls, sizes: list[int], rng: np.random.Generator, last_scale: float = 1.0) -> Mlp:
        weights, biases = [], []
        for k, (n_in, n_out) in enumerate(zip(sizes[:-1], sizes[1:], strict=True)):
            scale = last_scale if k == len(sizes) - 2 else 1.0
            # orthogonal-like: scaled normal, as PPO's usual initialisation is in spirit
            weights.append(rng.standard_normal((n_in, n_out)) * scale * np.sqrt(1.0 / n_in))
            biases.append(np.zeros(n_out))
        return cls(weights, biases)

    def forward(self, x: np.ndarray) -> tuple[np.ndarray, list[np.ndarray]]:
        """The output and each layer's input (for :meth:`backward`)."""
        inputs = []
        for k, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            inputs.append(x)
            x = x @ w + b
            if k < len(self.weights) - 1:
                x = np.tanh(x)
        return x, inputs

    def backward(self, grad: np.ndarray, inputs: list[np.ndarray]) -> list[np.ndarray]:
        """Gradients of every weight and bias (in :meth:`parameters`' order) given the loss's
        gradient with respect to the output."""
        grads_w: list[np.ndarray] = []
        grads_b: list[np.ndarray] = []
        for k in range(len(self.weights) - 1, -1, -1):
            x = inputs[k]
            grads_w.append(x.T @ grad)
            grads_b.append(grad.sum(axis=0))
            if k:
                grad = (grad @ self.weights[k].T) * (1.0 - x * x)  # x is tanh of the layer below
        return [*reversed(grads_w), *reversed(grads_b)]

    def parameters(self) -> list[np.ndarray]:
        return [*self.weights, *self.biases]


@dataclass
class Adam:
    parameters: list[np.ndarray]
    lr: float = 3e-4
    betas: tuple[float, float] = (0.9, 0.999)
    eps: float = 1e-8
    t: int = 0
    m: list[np.ndarray] = field(default_factory=list)
    v: list[np.ndarray] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.m = [np.zeros_like(p) for p in self.parameters]
        self.v = [np.zeros_like(p) for p in self.parameters]

    def step(self, grads: list[np.ndarray], max_norm: float = 0.5) -> None:
        norm = float(np.sqrt(sum(float((g * g).sum()) for g in grads)))
        scale = min(1.0, max_norm / max(norm, 1e-12))
        self.t += 1
        b1, b2 = self.betas
        for p, g, m, v in zip(self.parameters, grads, self.m, self.v, strict=True):
            g = g * scale
            m *= b1
            m += (1 - b1) * g
            v *= b2
            v += (1 - b2) * g * g
            p -= self.lr * (m / (1 - b1**self.t)) / (np.sqrt(v / (1 - b2**self.t)) + self.eps)


@dataclass
class Policy:
    """The Gaussian policy (its mean an MLP, its log std a parameter) and the value MLP."""

    actor: Mlp
    log_std: np.ndarray
    critic: Mlp

    @classmethod
    def build(
        cls, observation_size: int, action_size: int, rng: np.random.Generator, hidden: int = 64
    ) -> Policy:
        return cls(
            Mlp.build([observation_size, hidden, hidden, action_size], rng, last_scale=0.01),
            np.full(action_size, -0.5),
            Mlp.build([observation_size, hidden, hidden, 1], rng),
        )

    def act(self, obs: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Sampled actions, their log-probabilities and the values of ``obs``."""
        mean, _ = self.actor.forward(obs)
        actions = mean + np.exp(self.log_std) * rng.standard_normal(mean.shape)
        return actions, log_prob(actions, mean, self.log_std), self.critic.forward(obs)[0][:, 0]

    def value(self, obs: np.ndarray) -> np.ndarray:
        return self.critic.forward(obs)[0][:, 0]


def log_prob(actions: np.ndarray, mean: np.ndarray, log_std: np.ndarray) -> np.ndarray:
    z = (actions - mean) / np.exp(log_std)
    return -0.5 * (z * z).sum(axis=1) - log_std.sum() - 0.5 * actions.shape[1] * np.log(2 * np.pi)


def advantages(
    rewards: np.ndarray,
    values: np.ndarray,
    last_values: np.ndarray,
    ends: np.ndarray,
    gamma: float,
    lam: float,
) -> np.ndarray:
    """GAE over (T, N) rollouts; ``ends[t]``: step t ended its episode (no bootstrap past it;
    a truncated step's bootstrap is in its reward already)."""
    steps = len(rewards)
    out = np.zeros_like(rewards)
    running = np.zeros(rewards.shape[1])
    for t in range(steps - 1, -1, -1):
        following = last_values if t == steps - 1 else values[t + 1]
        keep = 1.0 - ends[t]
        delta = rewards[t] + gamma * following * keep - values[t]
        running = delta + gamma * lam * keep * running
        out[t] = running
    return out


def ppo_gradients(
    policy: Policy,
    obs: np.ndarray,
    actions: np.ndarray,
    old_log_prob: np.ndarray,
    adv: np.ndarray,
    returns: np.ndarray,
    clip: float = 0.2,
    value_coef: float = 0.5,
) -> tuple[list[np.ndarray], list[np.ndarray], dict[str, float]]:
    """The clipped surrogate's gradients (actor's parameters, then the log std) and the value
    loss's (critic's), of one minibatch, with the losses."""
    n = len(obs)
    mean, actor_inputs = policy.actor.forward(obs)
    std = np.exp(policy.log_std)
    new_log_prob = log_prob(actions, mean, policy.log_std)
    ratio = np.exp(new_log_prob - old_log_prob)
    unclipped, clipped = ratio * adv, np.clip(ratio, 1 - clip, 1 + clip) * adv
    loss = -np.minimum(unclipped, clipped).mean()
    active = unclipped <= clipped  # where the unclipped term is the minimum, its gradient flows
    d_log_prob = np.where(active, -adv * ratio, 0.0) / n
    z = (actions - mean) / std
    d_mean = d_log_prob[:, None] * z / std
    d_log_std = (d_log_prob[:, None] * (z * z - 1.0)).sum(axis=0)
    actor_grads = [*policy.actor.backward(d_mean, actor_inputs), d_log_std]
    value, critic_inputs = policy.critic.forward(obs)
    error = value[:, 0] - returns
    critic_grads = policy.critic.backward((value_coef * 2.0 * error / n)[:, None], critic_inputs)
    return (
        actor_grads,
        critic_grads,
        {
            "policy_loss": float(loss),
            "value_loss": float(value_coef * (error * error).mean()),
            "clip_fraction": float(np.mean(np.abs(ratio - 1) > clip)),
        },
    )
