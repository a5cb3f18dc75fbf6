"""One table of FleetNavigate as a PettingZoo ParallelEnv (MultiNavigate's API, on the fleet's
compiled step), for PettingZoo's checkers and for evaluating a fleet policy on a scene.

Agents ``robot_<k>``, k = 1..N; each agent's action, observation and reward are those of
the vector environment (:mod:`envs.fleet.vector`). As in MultiNavigate, an agent that
reaches its goal or touches something leaves ``agents`` and its robot stops where it is,
still in the others' way; the episode ends when every agent has left, or at
``time_limit_s``.
"""

from __future__ import annotations

import logging
from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from envs.fleet.engine import FleetEngine
from envs.fleet.scenes import LAYOUTS, draw_scene
from envs.fleet.vector import fleet_model, table_generators
from envs.navigate import NavigateEnv
from stack.occupancy import robot_radius_m

log = logging.getLogger(__name__)


def parallel_env(**kwargs: Any) -> FleetParallelEnv:
    return FleetParallelEnv(**kwargs)


class FleetParallelEnv(ParallelEnv):
    metadata = {"render_modes": [], "name": "fleet_navigate_v0"}

    def __init__(
        self,
        *,
        robots: int = 4,
        layout: str = "random",
        random_obstacles: int = 4,
        scenario: str = "four_robots",
        safety: str | None = "barriers",
        **settings: Any,
    ) -> None:
        """``layout`` and the rest as :class:`~envs.fleet.vector.FleetNavigateVectorEnv`'s;
        a scenario's layout brings its own robots (``robots`` is then its count)."""
        scene_config = NavigateEnv._load(layout) if layout not in LAYOUTS else None
        if scene_config is not None:
            robots = len(scene_config.scenario.robots)
        self.model = fleet_model(scenario, safety=safety, **settings)
        self.scene_config = scene_config or self.model.config
        self.layout, self.random_obstacles = layout, random_obstacles
        self.n = robots
        self.engine = FleetEngine(self.model, 1, robots)
        self.possible_agents = [f"robot_{k + 1}" for k in range(robots)]
        self.agents: list[str] = []
        n_rays = self.model.n_rays
        self._obs_space = spaces.Box(-1.0, 1.0, (6 + n_rays,), np.float32)
        self._act_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self._rng = table_generators(None, 1)[0]
        self._running = np.zeros(robots, bool)
        self._contacts = np.zeros(robots, np.int64)
        self.t_s = 0.0
        self._reset = False

    def observation_space(self, agent: str) -> spaces.Box:
        return self._obs_space

    def action_space(self, agent: str) -> spaces.Box:
        return self._act_space

    def reset(self, seed: int | None = None, options: dict | None = None):
        if seed is not None:
            self._rng = table_generators(seed, 1)[0]
        if options:
            # PettingZoo's API test passes made-up options and expects them to be ignored.
            log.warning("FleetNavigate's table ignores reset options %s", sorted(options))
        scene = draw_scene(
            self._rng,
            self.scene_config,
            self.layout,
            self.n,
            self.random_obstacles,
            robot_radius_m(self.model.config),
        )
        self.engine.load(0, scene)
        self.t_s = 0.0
        self.engine.time_left[:] = 1.0
        self._running[:] = True
        self._contacts[:] = 0
        self.agents = list(self.possible_agents)
        self._reset = True
        seen = self.engine.observe()
        observations = {a: seen[k].copy() for k, a in enumerate(self.possible_agents)}
        return observations, {a: self._info(k, False) for k, a in enumerate(self.possible_agents)}

    def step(self, actions: dict[str, np.ndarray]):
        if not self._reset:
            raise RuntimeError("FleetNavigate's table: step before reset")
        wished = np.zeros((self.n, 2))
        for k, agent in enumerate(self.possible_agents):
            if self._running[k] and agent in actions:
                wished[k] = np.asarray(actions[agent], dtype=np.float64).reshape(2)
        running = self._running.copy()
        out = self.engine.step(wished, running)
        self.t_s += self.model.step_s
        self.engine.time_left[:] = 1.0 - self.t_s / self.model.time_limit_s
        self._contacts += out.new_contacts
        reached = out.reached
        ended = reached | (self.model.end_on_contact & (out.new_contacts > 0))
        cut = ~ended & (self.t_s >= self.model.time_limit_s - 1e-9)
        observations, rewards, terminations, truncations, infos = {}, {}, {}, {}, {}
        for k, agent in enumerate(self.possible_agents):
            if not running[k]:
                continue
            observations[agent] = out.observations[k].copy()
            rewards[agent] = float(out.rewards[k])
            terminations[agent], truncations[agent] = bool(ended[k]), bool(cut[k])
            infos[agent] = self._info(k, bool(reached[k]))
        self._running &= ~(ended | cut)
        self.agents = [a for k, a in enumerate(self.possible_agents) if self._running[k]]
        return observations, rewards, terminations, truncations, infos

    def _info(self, k: int, reached: bool) -> dict[str, Any]:
        return {
            "distance_m": float(self.engine.distance[k]),
            "contacts": int(self._contacts[k]),
            "is_success": reached,
        }

    @property
    def poses(self) -> np.ndarray:
        return self.engine.poses.copy()

    def close(self) -> None:
        self.agents = []
