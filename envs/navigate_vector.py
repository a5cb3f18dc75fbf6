"""``Navigate`` as a vector environment: ``num_envs`` episodes on one twin, stepped in one call.

Each sub-environment is a Navigate episode (:mod:`envs.navigate`: the same action, state
observation, reward and ends) on a table of its own. The tables lie side by side in one
pymunk space, ``GAP_M`` of wall between them, so one physics step, one read of the
bodies and one compiled call each for the wheels, the range readings and the
observations serve them all: a Navigate step's own Python, about twice its physics, is
paid once for every sub-environment instead of once for each.

    envs = gym.make_vec("microbot_arena/Navigate-v0", num_envs=64,
                        vectorization_mode="vector_entry_point", random_obstacles=6)

Sub-environment i's episodes are drawn as Navigate draws them, the first from
``reset(seed=s)`` with seed s + i. Unlike a stack of Navigate environments, each robot is
built once (its wheel radii and motor gains, where the config spreads them), not each
episode, and the observations are the state ones only. A sub-environment whose episode
ended resets on the next step (gymnasium's next-step autoreset): that step's action is
ignored, its robot stands at its new start, and it returns the new episode's first
observation with a reward of 0. The info dict has an array per key with its ``_key``
mask, as gymnasium's vector environments have, and ``figures`` (:mod:`envs.episode`)
for the sub-environments whose episode ended.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from envs.episode import EpisodeLog
from envs.navigate import NavigateEnv, ray_map, step_reward
from envs.observation import state_observations
from stack.config import ArenaConfig
from stack.config.schema import Obstacle, RectObstacle
from stack.perception.rays import cast_rays_on_maps
from twin.physics import TwinWorld

GAP_M = 0.1
"""Wall between two sub-environments' tables [m]."""


class NavigateVectorEnv(VectorEnv):
    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, num_envs: int, **navigate: Any) -> None:
        """``navigate``: the arguments of :class:`~envs.navigate.NavigateEnv`, the same for
        every sub-environment (``observation="state"``, no render mode)."""
        if num_envs < 1:
            raise ValueError(f"NavigateVectorEnv: num_envs must be at least 1, got {num_envs}")
        self.navigate = NavigateEnv(**navigate)
        if self.navigate.observation_kind != "state" or self.navigate.render_mode is not None:
            raise ValueError(
                "NavigateVectorEnv: state observations and no render mode only; for camera "
                "observations or frames, stack NavigateEnv environments"
            )
        """Checks the arguments and draws each episode's obstacles, start and goal."""
        self.num_envs = num_envs
        self.single_observation_space = self.navigate.observation_space
        self.single_action_space = self.navigate.action_space
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        table = self.navigate.base_config.table
        self._origins = np.arange(num_envs) * (table.width_m + GAP_M)
        """Each sub-environment's table's x in the shared space [m] (all at y = 0)."""
        self._options = self.navigate.options(None)
        self._rngs = [np.random.default_rng() for _ in range(num_envs)]
        self._world: TwinWorld | None = None
        self._clearances = np.zeros((num_envs, 1, 1), np.float32)
        self._resolution_m = 0.0
        self._ranges = np.empty((num_envs, self.navigate.n_rays))
        self._goals = np.zeros((num_envs, 2))
        self._distance = np.zeros(num_envs)
        self._contacts = np.zeros(num_envs, np.int64)
        self._contacts_seen = 0
        self._first_step = np.zeros(num_envs, np.int64)
        self._ended = np.zeros(num_envs, bool)
        self._poses = np.zeros((num_envs, 3))
        """Each robot's pose on its own table after the last step."""
        self._velocities = np.zeros((num_envs, 3))
        self._logs = [EpisodeLog(1) for _ in range(num_envs)]

    @property
    def world(self) -> TwinWorld:
        """The twin of every sub-environment's table (after :meth:`reset`)."""
        if self._world is None:
            raise RuntimeError("NavigateVectorEnv: call reset() before using the episodes")
        return self._world

    # ---------------------------------------------------------------- resets
    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Every sub-environment's next episode. An int ``seed`` seeds sub-environment i with
        ``seed + i``; ``options`` are Navigate's but the scenario (the tables are the
        constructor's), and hold for the episodes that follow until the next reset."""
        if options and "scenario" in options:
            raise ValueError(
                "NavigateVectorEnv.reset: the scenario is the constructor's; got option 'scenario'"
            )
        self._options = self.navigate.options(options)
        if seed is None or isinstance(seed, int):
            seeds: list[int | None] = [None if seed is None else seed + i for i in range(self.num_envs)]
        elif len(seed) != self.num_envs:
            raise ValueError(
                f"NavigateVectorEnv.reset: {len(seed)} seeds for {self.num_envs} sub-environments"
            )
        else:
            seeds = list(seed)
        self._rngs = [seeding.np_random(one)[0] for one in seeds]
        configs = [self.navigate.episode_config(rng, self._options) for rng in self._rngs]
        self._world = TwinWorld(self._tables(configs), rng=np.random.default_rng(seeds[0]))
        maps = [ray_map(config) for config in configs]
        self._resolution_m = maps[0].resolution_m
        self._clearances = np.ascontiguousarray([m.clearance_m for m in maps], dtype=np.float32)
        self._contacts_seen = 0
        for i, config in enumerate(configs):
            self._begin(i, config)
        self._ended[:] = False
        self._read()
        return self._observe(), self._info(np.zeros(self.num_envs, bool))

    def _tables(self, configs: list[ArenaConfig]) -> ArenaConfig:
        """One config for the shared space: the tables side by side, walls between them, each
        table's obstacles and robot (id i + 1) moved onto it."""
        base = configs[0]
        width, height = base.table.width_m, base.table.height_m
        wall = base.table.wall_thickness_m
        obstacles = [
            _moved(o, x) for x, c in zip(self._origins, configs, strict=True) for o in c.scenario.obstacles
        ]
        obstacles += [
            RectObstacle(
                kind="rect", center_m=(x + width + GAP_M / 2, height / 2), size_m=(GAP_M, height + 2 * wall)
            )
            for x in self._origins[:-1]
        ]
        robots = []
        for i, (x, c) in enumerate(zip(self._origins, configs, strict=True)):
            robot = c.scenario.robots[0]
            start = (x + robot.start_xy_m[0], robot.start_xy_m[1])
            robots.append(robot.model_copy(update={"id": i + 1, "start_xy_m": start}))
        table = base.table.model_copy(update={"width_m": float(self._origins[-1] + width)})
        scenario = base.scenario.model_copy(update={"obstacles": obstacles, "robots": robots})
        return base.model_copy(update={"table": table, "scenario": scenario})

    def _begin(self, i: int, config: ArenaConfig) -> None:
        """Sub-environment i's episode of ``config`` starts: its robot stands at the start."""
        robot = config.scenario.robots[0]
        world = self.world
        world.place(
            i + 1,
            self._origins[i] + robot.start_xy_m[0],
            robot.start_xy_m[1],
            math.radians(robot.start_heading_deg),
        )
        self._goals[i] = robot.goal_xy_m
        self._distance[i] = math.hypot(
            robot.start_xy_m[0] - self._goals[i, 0], robot.start_xy_m[1] - self._goals[i, 1]
        )
        self._contacts[i] = 0
        self._first_step[i] = world.steps
        self._logs[i] = EpisodeLog(1)

    def _restart(self, i: int) -> None:
        """Sub-environment i's next episode, on the twin as it runs."""
        config = self.navigate.episode_config(self._rngs[i], self._options)
        if self._options["random_obstacles"]:
            count = len(config.scenario.obstacles)
            for k, obstacle in enumerate(config.scenario.obstacles):
                self.world.replace_obstacle(i * count + k, _moved(obstacle, self._origins[i]))
            self._clearances[i] = ray_map(config).clearance_m
        self._begin(i, config)

    # ------------------------------------------------------------------ step
    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        world = self.world
        actions = np.array(actions, dtype=np.float64).reshape(self.num_envs, 2)  # its own: clipped in place
        drive = self.navigate.drive
        left, right = self.navigate.actuation.of_actions(actions)
        restarted = self._ended
        left[restarted] = right[restarted] = 0.0
        v, w = drive.body_velocity(left, right)
        t = self._times()
        for i in range(self.num_envs):
            if restarted[i]:
                self._restart(i)
            else:
                self._logs[i].add(float(t[i]), self._poses[i : i + 1], left[i], right[i], v[i], w[i])
        world.command_fleet(left, right)
        world.step(self.navigate.substeps)
        self._first_step[restarted] = world.steps  # a new episode starts once its robot is down
        self._read()
        new_contacts = np.zeros(self.num_envs, np.int64)
        for contact in world.contacts.contacts[self._contacts_seen :]:
            new_contacts[contact.robot_id - 1] += 1
        self._contacts_seen = len(world.contacts)
        self._contacts += new_contacts
        poses = self._poses
        distance = np.hypot(poses[:, 0] - self._goals[:, 0], poses[:, 1] - self._goals[:, 1])
        reached = ~restarted & (distance <= self.navigate.goal_tolerance_m)
        dt = self.navigate.substeps * world.step_s
        rewards = np.where(restarted, 0.0, step_reward(self._distance - distance, dt, new_contacts, reached))
        terminated = reached | (~restarted & self.navigate.end_on_contact & (new_contacts > 0))
        t = self._times()
        truncated = ~restarted & ~terminated & (t >= self.navigate.time_limit_s - 1e-9)
        self._distance = distance
        self._ended = terminated | truncated
        info = self._info(reached)
        for k in np.flatnonzero(self._ended):
            figures = self._logs[k].figures(0, self._goals[k], float(t[k]), poses[k])
            self._add_info(info, {"figures": figures}, int(k))
        return self._observe(), rewards, terminated, truncated, info

    # ------------------------------------------------------------- observing
    def _read(self) -> None:
        """Every robot's pose on its own table, and velocity, from the twin."""
        state = self.world.state()
        self._poses = state[:, :3].copy()
        self._poses[:, 0] -= self._origins
        self._velocities = state[:, 3:]

    def _times(self) -> np.ndarray:
        """Each episode's time so far [s]."""
        return (self.world.steps - self._first_step) * self.world.step_s

    def _observe(self) -> np.ndarray:
        navigate = self.navigate
        cast_rays_on_maps(
            self._clearances,
            self._resolution_m,
            self._poses,
            navigate.ray_angles,
            navigate.max_range_m,
            self._ranges,
        )
        table = navigate.base_config.table
        return state_observations(
            self._poses,
            self._velocities,
            self._goals,
            self._ranges,
            max_speed_m_s=navigate.drive.max_speed_m_s,
            max_turn_rad_s=navigate.max_w,
            diagonal_m=math.hypot(table.width_m, table.height_m),
            time_left_fraction=1.0 - self._times() / navigate.time_limit_s,
            max_range_m=navigate.max_range_m,
        )

    def _info(self, reached: np.ndarray) -> dict[str, Any]:
        every = np.ones(self.num_envs, bool)
        return {
            "distance_m": self._distance.copy(),
            "_distance_m": every,
            "contacts": self._contacts.copy(),
            "_contacts": every,
            "is_success": reached,
            "_is_success": every,
            "t_s": self._times(),
            "_t_s": every,
        }


def _moved(obstacle: Obstacle, dx_m: float) -> Obstacle:
    """The obstacle ``dx_m`` along the x axis."""
    if obstacle.kind == "polygon":
        return obstacle.model_copy(update={"points_m": [(x + dx_m, y) for x, y in obstacle.points_m]})
    x, y = obstacle.center_m
    return obstacle.model_copy(update={"center_m": (x + dx_m, y)})
