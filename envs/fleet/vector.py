"""``FleetNavigate-v0``: MultiNavigate's robots on ``num_envs / robots_per_table`` tables at
once, one sub-environment per robot, for one policy shared by every robot.

    envs = gym.make_vec("microbot_arena/FleetNavigate-v0", num_envs=1024,
                        vectorization_mode="vector_entry_point", robots_per_table=16,
                        safety="barriers")

Every table steps in one compiled call (:mod:`envs.fleet.step_kernel`), not on pymunk: the
twin's wheels and kinematics exactly, its contacts as its bodies meet at these speeds
(the twin stays the reference; ``tests/envs/test_fleet_twin.py`` holds the two together).

## Action Space
``Box(-1, 1, (2,))`` per robot, as MultiNavigate's: (v, w) as fractions of the top speed
and turn rate (``action="velocity"``), or (left, right) of the wheels' top speed
(``action="wheels"``).

## Observation Space
``Box(-1, 1, (6 + n_rays,), float32)``, MultiNavigate's: the goal's distance and bearing,
the robot's speeds, the time left of its table's episode, and ``n_rays`` range readings that
see the obstacles, the table's edges and the other robots (as discs of a robot radius).

## Rewards
MultiNavigate's: 10 x the progress [m], less the seconds spent, 5 a new contact, plus 10 on
reaching the goal.

## Episode End
A robot's episode terminates at its goal (within ``goal_tolerance_m``) or, with
``end_on_contact``, on a contact (both robots of a robot-robot contact); it is truncated
when its table's episode reaches ``time_limit_s``. Next-step autoreset: a robot whose
episode ended starts again on the next step (that step's action ignored, reward 0) at a new
free start with a new goal on its table, which goes on; a table whose time is up starts a
new episode whole (a new layout, new obstacles). Table t's episodes are drawn from its own
generator, spawned from ``reset(seed=...)``'s seed.

## Arguments
``robots_per_table`` (N, dividing ``num_envs``), ``safety`` (None, ``"barriers"``,
``"circle_rules"``, ``"circle_rules_barriers"``), ``layout`` (``"random"``,
``"antipodal"``, ``"mixed"`` or a scenario's name: :mod:`envs.fleet.scenes`),
``random_obstacles`` (per random table), ``scenario`` (the config: table, robots,
physics; for a scenario layout also its scene), ``action``, ``n_rays``, ``max_range_m``,
``time_limit_s``, ``substeps``, ``goal_tolerance_m``, ``end_on_contact``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from envs.fleet.engine import FleetEngine
from envs.fleet.model import FleetModel
from envs.fleet.scenes import LAYOUTS, draw_scene, free_point, spacing_m, start_and_goal
from envs.navigate import NavigateEnv
from stack.occupancy import robot_radius_m
from twin.settings import twin_settings


def fleet_model(scenario: str = "four_robots", **settings: Any) -> FleetModel:
    """The model of ``scenario``'s config (its table, robots, physics and safety settings),
    with ``substeps`` defaulting to the config's ``physics.env_substeps``."""
    config = NavigateEnv._load(scenario)
    if settings.get("substeps") is None:
        settings["substeps"] = twin_settings(config).physics.env_substeps
    return FleetModel(config=config, **settings)


def table_generators(seed: int | None, tables: int) -> list[np.random.Generator]:
    """One generator per table, spawned from ``seed`` (fresh entropy for None)."""
    return [np.random.default_rng(child) for child in np.random.SeedSequence(seed).spawn(tables)]


class FleetNavigateVectorEnv(VectorEnv):
    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(
        self,
        num_envs: int,
        *,
        robots_per_table: int = 4,
        layout: str = "random",
        random_obstacles: int = 4,
        scenario: str = "four_robots",
        safety: str | None = "barriers",
        action: str = "velocity",
        n_rays: int = 16,
        max_range_m: float = 0.5,
        time_limit_s: float = 60.0,
        substeps: int | None = None,
        goal_tolerance_m: float = 0.03,
        end_on_contact: bool = True,
    ) -> None:
        if robots_per_table < 1 or num_envs < 1 or num_envs % robots_per_table:
            raise ValueError(
                f"FleetNavigate: num_envs ({num_envs}) must be a positive multiple of "
                f"robots_per_table ({robots_per_table})"
            )
        if random_obstacles < 0:
            raise ValueError(f"FleetNavigate: random_obstacles must be at least 0, got {random_obstacles}")
        self.model = fleet_model(
            scenario,
            action=action,
            safety=safety,
            n_rays=n_rays,
            max_range_m=max_range_m,
            time_limit_s=time_limit_s,
            substeps=substeps,
            goal_tolerance_m=goal_tolerance_m,
            end_on_contact=end_on_contact,
        )
        self.layout = layout
        self.scene_config = self.model.config if layout in LAYOUTS else NavigateEnv._load(layout)
        self.random_obstacles = random_obstacles
        self.num_envs = num_envs
        self.robots_per_table = robots_per_table
        self.tables = num_envs // robots_per_table
        self.single_observation_space = spaces.Box(-1.0, 1.0, (6 + n_rays,), np.float32)
        self.single_action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.engine = FleetEngine(self.model, self.tables, robots_per_table)
        self.radius_m = robot_radius_m(self.model.config)
        self._spacing_m = spacing_m(self.model.config, robots_per_table)
        self._rngs = table_generators(None, self.tables)
        self._table_t = np.zeros(self.tables)
        self._robot_t = np.zeros(num_envs)
        self._ended = np.zeros(num_envs, bool)
        self._contacts = np.zeros(num_envs, np.int64)
        self._everyone = np.ones(num_envs, bool)
        self._started = False

    # ---------------------------------------------------------------- resets
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Every table's next episode; an int ``seed`` seeds table t with the t-th child of
        its seed sequence. No options."""
        if options:
            raise ValueError(f"FleetNavigate.reset takes no options, got {sorted(options)}")
        if seed is not None and not isinstance(seed, int | np.integer):
            raise ValueError(f"FleetNavigate.reset: seed must be an int or None, got {seed!r}")
        self._rngs = table_generators(None if seed is None else int(seed), self.tables)
        for t in range(self.tables):
            self._new_table(t)
        self._ended[:] = False
        self._started = True
        self._set_time_left()
        return self.engine.observe().copy(), self._info(np.zeros(self.num_envs, bool))

    def _new_table(self, t: int) -> None:
        scene = draw_scene(
            self._rngs[t],
            self.scene_config,
            self.layout,
            self.robots_per_table,
            self.random_obstacles,
            self.radius_m,
        )
        self.engine.load(t, scene)
        mine = self.engine.robots_of(t)
        self._table_t[t] = 0.0
        self._robot_t[mine] = 0.0
        self._contacts[mine] = 0

    def _respawn(self, r: int) -> None:
        """Robot r's next episode on its table, which goes on: a free start away from the
        others where they stand now, a goal away from theirs."""
        engine = self.engine
        t = r // self.robots_per_table
        mine = engine.robots_of(t)
        others = np.arange(mine.start, mine.stop) != r
        clearance = engine.clearances[t]
        rng = self._rngs[t]
        config = self.model.config
        try:
            start, goal = start_and_goal(
                rng,
                config,
                clearance,
                engine.poses[mine][others, :2],
                engine.goals[mine][others],
                self.radius_m,
                self._spacing_m,
            )
        except ValueError:  # a crowded table: it stays where it is, with a new goal
            start = engine.poses[r, :2].copy()
            goal = free_point(rng, config, clearance, np.zeros((0, 2)), 0.0, self.radius_m)
        engine.place(r, np.array([*start, rng.uniform(-math.pi, math.pi)]), goal)
        self._robot_t[r] = 0.0
        self._contacts[r] = 0

    # ------------------------------------------------------------------ step
    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        if not self._started:
            raise RuntimeError("FleetNavigate.step before reset")
        restarted = self._ended
        n = self.robots_per_table
        any_restarted = bool(restarted.any())
        if any_restarted:
            whole = self._table_t >= self.model.time_limit_s - 1e-9
            for t in np.flatnonzero(whole):
                self._new_table(int(t))
            for r in np.flatnonzero(restarted & ~np.repeat(whole, n)):
                self._respawn(int(r))
        running = ~restarted
        out = self.engine.step(actions, running)
        step_s = self.model.step_s
        self._table_t += step_s
        self._robot_t += step_s
        if any_restarted:
            self._table_t[whole] = 0.0  # a new episode starts once its robots are down
            self._robot_t[restarted] = 0.0
        self._set_time_left()
        contacts = out.new_contacts
        self._contacts += contacts
        reached = running & out.reached
        rewards = np.where(restarted, 0.0, out.rewards)
        terminated = reached | (running & self.model.end_on_contact & (contacts > 0))
        table_out = np.repeat(self._table_t >= self.model.time_limit_s - 1e-9, n)
        truncated = running & ~terminated & table_out
        self._ended = terminated | truncated
        return out.observations, rewards, terminated, truncated, self._info(reached)

    def _set_time_left(self) -> None:
        by_table = self.engine.time_left.reshape(self.tables, self.robots_per_table)
        by_table[:] = (1.0 - self._table_t / self.model.time_limit_s)[:, None]

    def _info(self, reached: np.ndarray) -> dict[str, Any]:
        every = self._everyone
        return {
            "distance_m": self.engine.distance.copy(),
            "_distance_m": every,
            "contacts": self._contacts.copy(),
            "_contacts": every,
            "is_success": reached,
            "_is_success": every,
            "t_s": self._robot_t.copy(),
            "_t_s": every,
        }

    @property
    def poses(self) -> np.ndarray:
        """(num_envs, 3) every robot's pose on its own table."""
        return self.engine.poses.copy()
