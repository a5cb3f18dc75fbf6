"""``MultiNavigate``: every robot of a scenario drives to its own goal (PettingZoo ParallelEnv).

One agent per robot, named ``robot_<id>``. Each agent's action and
observation are those of ``Navigate`` (see :mod:`envs.navigate`), except that
the range readings also see the other robots (as discs of a robot radius).
With ``monitor=True`` the project's safety filter (``safety``, by default the
one ``safety.filter`` names) runs in the loop, as in the mission: each step
the agents' (v, w) pass through it, so a robot the circle rules hold gets
zero wheel speeds whatever its policy asks, and with ``safety="barriers"``
every action is bent as little as keeps the robots apart and off the
obstacles (safe multi-agent learning); policies can be studied with and
without it.

Rewards, terminations and truncations are per agent as in ``Navigate``; an
agent that reaches its goal or touches something leaves ``agents`` and its
robot stops, and its last info dict carries its ``figures`` (:mod:`envs.episode`).
``parallel_env(**kwargs)`` builds one (PettingZoo's convention).
"""

from __future__ import annotations

import logging
import math
from typing import Any

import cv2
import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from envs.episode import EpisodeLog
from envs.navigate import NavigateEnv, random_obstacles
from envs.observation import state_observations
from stack.config import config_from_dict
from stack.geometry import obstacle_outline
from stack.kinematics import DiffDrive
from stack.occupancy import build_map, robot_radius_m
from stack.perception.rays import cast_fleet_rays
from stack.runtime.actuation import Actuation
from stack.safety.base import SafetyFilter
from stack.safety.registry import build_safety_filter
from twin.physics import TwinWorld
from twin.renderer import SyntheticCamera
from twin.settings import twin_settings

log = logging.getLogger(__name__)


def parallel_env(**kwargs: Any) -> MultiNavigateEnv:
    return MultiNavigateEnv(**kwargs)


class MultiNavigateEnv(ParallelEnv):
    metadata = {"render_modes": ["rgb_array"], "name": "multi_navigate_v0", "render_fps": 30}

    def __init__(
        self,
        *,
        scenario: str = "four_robots",
        n_rays: int = 16,
        max_range_m: float = 0.5,
        time_limit_s: float = 60.0,
        substeps: int | None = None,
        goal_tolerance_m: float = 0.03,
        end_on_contact: bool = True,
        monitor: bool = False,
        safety: str | None = None,
        random_obstacles: int = 0,
        render_mode: str | None = None,
    ) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.base_config = NavigateEnv._load(scenario)
        self.scenario = scenario
        self.n_rays, self.max_range_m = n_rays, max_range_m
        self.time_limit_s = time_limit_s
        self.substeps = substeps or twin_settings(self.base_config).physics.env_substeps
        self.goal_tolerance_m, self.end_on_contact = goal_tolerance_m, end_on_contact
        self.use_monitor = monitor
        self.safety = safety
        if safety is not None:
            from stack.safety.registry import SAFETY_FILTERS

            SAFETY_FILTERS.check(safety)
        self.random_obstacles = random_obstacles
        self.render_mode = render_mode
        self.ids = [r.id for r in self.base_config.scenario.robots]
        self.possible_agents = [f"robot_{rid}" for rid in self.ids]
        self.agents: list[str] = []
        self.drive = DiffDrive.from_config(self.base_config.robot)
        self.max_w = self.drive.max_turn_rad_s
        self._angles = np.linspace(0.0, 2 * np.pi, n_rays, endpoint=False)
        self._obs_space = spaces.Box(-1.0, 1.0, (6 + n_rays,), np.float32)
        self._act_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self._world: TwinWorld | None = None
        self._camera: SyntheticCamera | None = None
        self._rng = np.random.default_rng()

    def observation_space(self, agent: str) -> spaces.Box:
        return self._obs_space

    def action_space(self, agent: str) -> spaces.Box:
        return self._act_space

    @property
    def world(self) -> TwinWorld:
        """The episode's twin (after :meth:`reset`)."""
        if self._world is None:
            raise RuntimeError(f"{type(self).__name__}: call reset() before using the episode")
        return self._world

    def reset(self, seed: int | None = None, options: dict | None = None):
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        options = options or {}
        unknown = set(options) - {"scenario", "random_obstacles"}
        if unknown:
            # PettingZoo's API test passes made-up options and expects them to be ignored.
            log.warning(
                "MultiNavigate.reset ignores unknown options %s (known: scenario, random_obstacles)",
                sorted(unknown),
            )
        if "scenario" in options:
            self.base_config = NavigateEnv._load(options["scenario"])
        count = int(options.get("random_obstacles", self.random_obstacles))
        tree = self.base_config.model_dump(mode="json")
        tree["robot"]["firmware_watchdog_s"] = 1e9
        if count:
            keep_clear = [r.start_xy_m for r in self.base_config.scenario.robots] + [
                r.goal_xy_m for r in self.base_config.scenario.robots if r.goal_xy_m is not None
            ]
            tree["scenario"]["obstacles"] = random_obstacles(
                self._rng, count, self.base_config, keep_clear_m=keep_clear, clearance_m=0.12
            )
        self.config = config_from_dict(tree, source="<MultiNavigate episode>")
        self.ids = [r.id for r in self.config.scenario.robots]
        self.possible_agents = [f"robot_{rid}" for rid in self.ids]
        self.agents = list(self.possible_agents)
        self._world = TwinWorld(self.config, rng=self._rng)
        self.goals = np.array([r.goal_xy_m for r in self.config.scenario.robots], dtype=float)
        self.map = build_map(
            [obstacle_outline(o) for o in self.config.scenario.obstacles],
            width_m=self.config.table.width_m,
            height_m=self.config.table.height_m,
            resolution_m=0.004,
            guard_m=0.0,
        )
        self.monitor: SafetyFilter | None = (
            build_safety_filter(self.config, self.ids, self.safety) if self.use_monitor else None
        )
        if self.monitor is not None:
            self.monitor.use_map(self.map)
        self._actuation = Actuation(self.drive, self.monitor)
        """The step from the agents' actions to the wheels, the mission's (the filter and the
        saturation: :mod:`stack.runtime.actuation`)."""
        self._camera = None
        self._contacts = np.zeros(len(self.ids), int)
        self._contacts_seen = 0
        self._index = {rid: k for k, rid in enumerate(self.ids)}
        self._slot = {agent: k for k, agent in enumerate(self.possible_agents)}
        self._running_slots = np.arange(len(self.ids))
        """The robots of :attr:`agents`, by index, in its order."""
        self._radius_m = robot_radius_m(self.config)
        self._diagonal_m = math.hypot(self.config.table.width_m, self.config.table.height_m)
        self._poses = poses = self.world.poses()
        self._distance = np.hypot(poses[:, 0] - self.goals[:, 0], poses[:, 1] - self.goals[:, 1])
        self._log = EpisodeLog(len(self.ids))
        seen = self._observe(poses)
        observations = {a: seen[k] for k, a in enumerate(self.possible_agents)}
        everyone = np.arange(len(self.ids))
        return observations, self._infos(list(self.possible_agents), everyone, np.zeros(len(self.ids), bool))

    def step(self, actions: dict[str, np.ndarray]):
        if self._world is None:
            raise RuntimeError("MultiNavigate.step before reset")
        poses = self._poses  # where the last step left them
        running = self.agents
        wished = self._wished_actions(actions)
        actuation = self._actuation
        v, w = actuation.velocities(wished)
        active = np.zeros(len(self.ids), bool)
        active[self._running_slots] = True
        step = actuation(poses, v, w, active, self.world.time_s)
        left, right = step.left_rpm, step.right_rpm
        self.world.command_fleet(left, right)
        self._log.add(self.world.time_s, poses, left, right, *self.drive.body_velocity(left, right))
        self.world.step(self.substeps)
        self._poses = poses = self.world.poses()
        velocities = self.world.velocities()
        distance = np.hypot(poses[:, 0] - self.goals[:, 0], poses[:, 1] - self.goals[:, 1])
        new_contacts = np.zeros(len(self.ids), int)
        contacts = self.world.contacts.contacts
        if len(contacts) > self._contacts_seen:
            for contact in contacts[self._contacts_seen :]:
                new_contacts[self._index[contact.robot_id]] += 1
                if contact.other.kind == "robot":
                    new_contacts[self._index[contact.other.index]] += 1
            self._contacts_seen = len(contacts)
            self._contacts += new_contacts
        dt = self.substeps * self.world.step_s
        seen = self._observe(poses, velocities)
        out_of_time = self.world.time_s >= self.time_limit_s - 1e-9
        reached = distance <= self.goal_tolerance_m
        reward = 10.0 * (self._distance - distance) - dt - 5.0 * new_contacts + 10.0 * reached
        ended = reached | (self.end_on_contact & (new_contacts > 0))
        cut = ~ended & out_of_time
        self._distance = distance  # before the infos: they report where each robot is now
        # Per agent by whole-fleet arrays over the running robots' slots, zipped into the dicts.
        slots = self._running_slots
        done = ended[slots] | cut[slots]
        observations = dict(zip(running, seen[slots], strict=True))
        rewards = dict(zip(running, reward[slots].tolist(), strict=True))
        terminations = dict(zip(running, ended[slots].tolist(), strict=True))
        truncations = dict(zip(running, cut[slots].tolist(), strict=True))
        infos = self._infos(running, slots, reached)
        if done.any():
            for agent, k in zip(running, slots.tolist(), strict=True):
                if ended[k] or cut[k]:
                    infos[agent]["figures"] = self._log.figures(k, self.goals[k], self.world.time_s, poses[k])
            self._running_slots = slots = slots[~done]
            self.agents = [self.possible_agents[k] for k in slots.tolist()]
        return observations, rewards, terminations, truncations, infos

    def _wished_actions(self, actions: dict[str, np.ndarray]) -> np.ndarray:
        """(N, 2) float64: each running agent's action, in the order of ``possible_agents``;
        zeros for the agents that left or sent none."""
        wished = np.zeros((len(self.ids), 2))
        given = [agent for agent in self.agents if agent in actions]
        if not given:
            return wished
        stacked = np.array([actions[agent] for agent in given], dtype=np.float64)
        if stacked.shape != (len(given), 2):  # a scalar, a (1, 2), a wrong size: one by one
            stacked = np.array([np.asarray(actions[a], dtype=np.float64).reshape(2) for a in given])
        if len(given) == len(self.agents):
            wished[self._running_slots] = stacked
        else:
            wished[[self._slot[agent] for agent in given]] = stacked
        return wished

    def _infos(self, agents: list[str], slots: np.ndarray, reached: np.ndarray) -> dict[str, dict[str, Any]]:
        """Each of ``agents`` (the robots of ``slots``) its distance to its goal, its contacts so far
        and whether it reached its goal."""
        return {
            agent: {"distance_m": d, "contacts": c, "is_success": r}
            for agent, d, c, r in zip(
                agents,
                self._distance[slots].tolist(),
                self._contacts[slots].tolist(),
                reached[slots].tolist(),
                strict=True,
            )
        }

    def _observe(self, poses: np.ndarray, velocities: np.ndarray | None = None) -> np.ndarray:
        """(N, 6 + R): every agent's observation, the other robots stopping its rays too."""
        rays = cast_fleet_rays(self.map, poses, self._angles, self.max_range_m, self._radius_m)
        return state_observations(
            poses,
            self.world.velocities() if velocities is None else velocities,
            self.goals,
            rays,
            max_speed_m_s=self.drive.max_speed_m_s,
            max_turn_rad_s=self.max_w,
            diagonal_m=self._diagonal_m,
            time_left_fraction=1.0 - self.world.time_s / self.time_limit_s,
            max_range_m=self.max_range_m,
        )

    def render(self):
        if self.render_mode != "rgb_array" or self._world is None:
            return None
        if self._camera is None:
            self._camera = SyntheticCamera(self.config, self.ids, self._rng)
        image = self._camera.render(self.world.poses(), self.world.velocities())
        return cv2.cvtColor(image, cv2.COLOR_GRAY2RGB)

    def close(self) -> None:
        self._world = None
