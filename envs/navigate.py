"""``Navigate``: one robot of the twin drives to a goal among the table's obstacles.

The environment runs the twin's physics (the same pymunk model, wheel lag,
traction and contacts as ``arena run``) and, for ``observation="camera"`` and
``render_mode="rgb_array"``, its synthetic camera. Wheel commands go to the
robot directly, without the radio's pacing: one command per step.

## Action Space
``Box(-1, 1, (2,))``. With ``action="velocity"`` (default): (v, w) as fractions
of the robot's top speed (0.25 m/s) and top turn rate (10 rad/s), turned into
wheel speeds and scaled down together if a wheel would pass 150 RPM. With
``action="wheels"``: (left, right) as fractions of 150 RPM.

## Observation Space
``observation="state"`` (default): ``Box(-1, 1, (6 + n_rays,), float32)``:
distance to the goal / table diagonal, sin and cos of the goal's bearing
relative to the heading, v and w as fractions of their limits, the time left
as a fraction of the limit, then ``n_rays`` range readings (evenly spread
from the heading, counter-clockwise) from the robot's centre to the nearest
obstacle or table edge, divided by ``max_range_m``. Ground truth: this is a
state-feedback environment.
``observation="camera"``: ``Box(0, 255, (H, W, 3), uint8)``: the overhead frame
downscaled to ``camera_size`` (W, H).

## Rewards
Per step: 10 x the progress towards the goal [m], minus 1 per second spent,
minus 5 for each new contact; plus 10 on reaching the goal.

## Episode End
Terminated when the robot's centre is within ``goal_tolerance_m`` of the goal,
or, with ``end_on_contact=True`` (default), when it touches anything.
Truncated at ``time_limit_s``. The info dict carries ``distance_m``,
``contacts`` and ``is_success``; at the episode's last step also ``figures``,
the mission report's figures of the episode (:mod:`envs.episode`).

## Arguments
``scenario`` (name or file; its first robot's start and goal, its obstacles),
``random_obstacles`` (0: the scenario's; n > 0: n random circles and boxes,
seeded by ``reset(seed=...)``), ``random_start_goal``, ``substeps`` (physics
steps per env step; default ``physics.env_substeps`` of the config), and the
ones named above. ``reset(options=...)`` takes
``scenario``, ``random_obstacles`` and ``random_start_goal`` too.
"""

from __future__ import annotations

import math
from typing import Any

import cv2
import gymnasium as gym
import numpy as np
from gymnasium import spaces

from envs.episode import EpisodeLog
from envs.observation import observation_camera, state_observations
from stack.config import ArenaConfig, ConfigError, config_from_dict, load_config
from stack.geometry import obstacle_outline
from stack.kinematics import DiffDrive
from stack.occupancy import OccupancyMap, build_map, robot_radius_m
from stack.perception.rays import cast_rays
from stack.runtime.actuation import ACTION_KINDS, Actuation
from twin.physics import TwinWorld
from twin.renderer import SyntheticCamera
from twin.settings import twin_settings

OBSERVATIONS = ("state", "camera")


class NavigateEnv(gym.Env):
    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(
        self,
        *,
        scenario: str = "geometric",
        observation: str = "state",
        action: str = "velocity",
        n_rays: int = 16,
        max_range_m: float = 0.5,
        time_limit_s: float = 30.0,
        substeps: int | None = None,
        goal_tolerance_m: float = 0.03,
        end_on_contact: bool = True,
        random_obstacles: int = 0,
        random_start_goal: bool = False,
        camera_size: tuple[int, int] = (96, 64),
        render_mode: str | None = None,
    ) -> None:
        if observation not in OBSERVATIONS:
            raise ValueError(f"observation must be one of {OBSERVATIONS}, got {observation!r}")
        if action not in ACTION_KINDS:
            raise ValueError(f"action must be one of {ACTION_KINDS}, got {action!r}")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        if n_rays < 1 or (substeps is not None and substeps < 1) or time_limit_s <= 0 or max_range_m <= 0:
            raise ValueError("n_rays and substeps must be at least 1, time_limit_s and max_range_m positive")
        self.observation_kind = observation
        self.action_kind = action
        self.n_rays = n_rays
        self.max_range_m = max_range_m
        self.time_limit_s = time_limit_s
        self.goal_tolerance_m = goal_tolerance_m
        self.end_on_contact = end_on_contact
        self.camera_size = camera_size
        self.render_mode = render_mode
        self._options = {
            "scenario": scenario,
            "random_obstacles": random_obstacles,
            "random_start_goal": random_start_goal,
        }
        self.base_config = self._load(scenario)
        self.substeps = substeps or twin_settings(self.base_config).physics.env_substeps
        self.drive = DiffDrive.from_config(self.base_config.robot)
        self.max_w = self.drive.max_turn_rad_s
        self.actuation = Actuation(self.drive, action=action)
        """The step from an action to the wheels, the mission's (:mod:`stack.runtime.actuation`)."""
        self.action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        if observation == "state":
            self.observation_space = spaces.Box(-1.0, 1.0, (6 + n_rays,), np.float32)
        else:
            w, h = camera_size
            self.observation_space = spaces.Box(0, 255, (h, w, 3), np.uint8)
        self.ray_angles = np.linspace(0.0, 2 * np.pi, n_rays, endpoint=False)
        self._ray_buffer = np.empty(n_rays)
        self._world: TwinWorld | None = None
        self._camera: SyntheticCamera | None = None
        """The full camera, for render()."""
        self._eye: SyntheticCamera | None = None
        """The small camera of camera observations."""

    # ---------------------------------------------------------------- set-up
    @staticmethod
    def _load(scenario: str) -> ArenaConfig:
        try:
            config = load_config(scenario)
        except ConfigError as exc:
            raise ValueError(f"Navigate: {exc}") from None
        if not config.scenario.robots or config.scenario.robots[0].goal_xy_m is None:
            raise ValueError(f"Navigate: scenario {scenario!r} has no robot with a goal")
        return config

    def options(self, options: dict[str, Any] | None) -> dict[str, Any]:
        """The constructor's episode options, overridden by ``options`` (reset's)."""
        merged = dict(self._options)
        for key, value in (options or {}).items():
            if key not in merged:
                raise ValueError(f"Navigate.reset: unknown option {key!r}; known: {sorted(merged)}")
            merged[key] = value
        return merged

    def episode_config(self, rng: np.random.Generator, options: dict[str, Any]) -> ArenaConfig:
        """An episode's config: its obstacles, and its robot's start and goal, drawn from
        ``rng`` as ``options`` (the constructor's, overridden by reset's) ask."""
        base = (
            self._load(options["scenario"])
            if options["scenario"] != self._options["scenario"]
            else self.base_config
        )
        tree = base.model_dump(mode="json")
        tree["robot"]["firmware_watchdog_s"] = 1e9  # one command per step, never stale
        robot = dict(tree["scenario"]["robots"][0])
        if options["random_obstacles"]:
            tree["scenario"]["obstacles"] = random_obstacles(rng, int(options["random_obstacles"]), base)
        if options["random_start_goal"] or options["random_obstacles"]:
            table_only = {**tree, "scenario": {**tree["scenario"], "robots": []}}
            obstacles = config_from_dict(table_only, source="<Navigate episode>").scenario.obstacles
            start, goal = random_free_points(rng, base, [obstacle_outline(o) for o in obstacles])
            robot["start_xy_m"], robot["goal_xy_m"] = list(start), list(goal)
            robot["start_heading_deg"] = float(rng.uniform(-180, 180))
        tree["scenario"]["robots"] = [robot]
        return config_from_dict(tree, source="<Navigate episode>")

    @property
    def world(self) -> TwinWorld:
        """The episode's twin (after :meth:`reset`)."""
        if self._world is None:
            raise RuntimeError(f"{type(self).__name__}: call reset() before using the episode")
        return self._world

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self.config = self.episode_config(self.np_random, self.options(options))
        self._world = TwinWorld(self.config, rng=self.np_random)
        self.goal = np.array(self.config.scenario.robots[0].goal_xy_m)
        self.map: OccupancyMap = ray_map(self.config)
        self._camera = self._eye = None
        self.t_s = 0.0
        self._contacts = 0
        self._poses = self.world.poses()
        self._robot_id = int(self.world.ids[0])
        self._diagonal_m = math.hypot(self.config.table.width_m, self.config.table.height_m)
        self._distance = float(np.linalg.norm(self._poses[0, :2] - self.goal))
        self._log = EpisodeLog(1)
        return self._observe(), self._info()

    # ------------------------------------------------------------------ step
    def step(self, action):
        if self._world is None:
            raise RuntimeError("Navigate.step before reset")
        first, second = np.asarray(action, dtype=np.float64).reshape(2).tolist()  # floats: one robot
        left, right = self.actuation.of_action(first, second)
        drive = self.drive
        world = self.world
        world.command_wheels(self._robot_id, left, right)
        self._log.add(self.t_s, self._poses, left, right, *drive.body_velocity(left, right))
        world.step(self.substeps)
        self.t_s = world.time_s
        self._poses = poses = world.poses()  # once a step: the log, the reward, the observation
        distance = math.hypot(poses[0, 0] - self.goal[0], poses[0, 1] - self.goal[1])
        new_contacts = len(world.contacts) - self._contacts
        self._contacts = len(world.contacts)
        reached = distance <= self.goal_tolerance_m
        reward = step_reward(self._distance - distance, self.substeps * world.step_s, new_contacts, reached)
        self._distance = distance
        terminated = reached or (self.end_on_contact and new_contacts > 0)
        truncated = not terminated and self.t_s >= self.time_limit_s - 1e-9
        info = self._info(reached)
        if terminated or truncated:
            info["figures"] = self._log.figures(0, self.goal, self.t_s, poses[0])
        return self._observe(), float(reward), terminated, truncated, info

    def _info(self, reached: bool = False) -> dict[str, Any]:
        return {
            "distance_m": self._distance,
            "contacts": self._contacts,
            "is_success": reached,
            "t_s": self.t_s,
        }

    # ------------------------------------------------------------- observing
    def _observe(self) -> np.ndarray:
        if self.observation_kind == "camera":
            if self._eye is None:
                small = observation_camera(self.config, self.camera_size)
                self._eye = SyntheticCamera(small, [int(i) for i in self.world.ids], self.np_random)
            frame = self._rgb(self._eye.render(self._poses, self.world.velocities()))
            return cv2.resize(frame, self.camera_size, interpolation=cv2.INTER_AREA)
        pose = self._poses[0]
        return state_observations(
            self._poses,
            self.world.velocities(),
            self.goal[None, :],
            self.ranges(pose[:2], pose[2])[None, :],
            max_speed_m_s=self.drive.max_speed_m_s,
            max_turn_rad_s=self.max_w,
            diagonal_m=self._diagonal_m,
            time_left_fraction=1.0 - self.t_s / self.time_limit_s,
            max_range_m=self.max_range_m,
        )[0]

    def ranges(self, point: np.ndarray, heading: float) -> np.ndarray:
        """Distances [m] along the rays to the nearest obstacle or edge, capped at max_range_m."""
        return cast_rays(self.map, point, heading, self.ray_angles, self.max_range_m, self._ray_buffer)

    def _frame(self) -> np.ndarray:
        if self._camera is None:
            self._camera = SyntheticCamera(self.config, [int(i) for i in self.world.ids], self.np_random)
        return self._rgb(self._camera.render(self.world.poses(), self.world.velocities()))

    @staticmethod
    def _rgb(image: np.ndarray) -> np.ndarray:
        return (
            cv2.cvtColor(image, cv2.COLOR_GRAY2RGB)
            if image.ndim == 2
            else cv2.cvtColor(image, cv2.COLOR_BGR2RGB)
        )

    def render(self):
        if self.render_mode == "rgb_array":
            return self._frame()
        return None


def ray_map(config: ArenaConfig) -> OccupancyMap:
    """The map the range readings are cast on: the episode's obstacles, 4 mm cells."""
    outlines = [obstacle_outline(o) for o in config.scenario.obstacles]
    return build_map(
        outlines,
        width_m=config.table.width_m,
        height_m=config.table.height_m,
        resolution_m=0.004,
        guard_m=0.0,
    )


def step_reward(
    progress_m: float | np.ndarray, dt_s: float, new_contacts: int | np.ndarray, reached: bool | np.ndarray
) -> float | np.ndarray:
    """A step's reward (floats for one environment, arrays for many): 10 x the progress
    towards the goal [m], less the seconds spent and 5 a new contact, and 10 on reaching it."""
    return 10.0 * progress_m - dt_s - 5.0 * new_contacts + 10.0 * reached


def random_obstacles(
    rng: np.random.Generator,
    count: int,
    config: ArenaConfig,
    keep_clear_m: list | None = None,
    clearance_m: float = 0.0,
) -> list[dict]:
    """``count`` circles and boxes, clear of the reference markers' corners and, by
    ``clearance_m`` from their centres, of the points in ``keep_clear_m`` (robots, goals)."""
    w, h = config.table.width_m, config.table.height_m
    clear = np.asarray(keep_clear_m if keep_clear_m else np.zeros((0, 2)), dtype=float).reshape(-1, 2)
    out: list[dict[str, Any]] = []
    for _ in range(1000 * max(count, 1)):
        if len(out) == count:
            break
        x, y = rng.uniform([0.15, 0.12], [w - 0.15, h - 0.12])
        if len(clear) and np.min(np.hypot(clear[:, 0] - x, clear[:, 1] - y)) < clearance_m + 0.085:
            continue
        if rng.random() < 0.5:
            out.append(
                {
                    "kind": "circle",
                    "center_m": [float(x), float(y)],
                    "radius_m": float(rng.uniform(0.02, 0.06)),
                }
            )
        else:
            size = rng.uniform(0.03, 0.12, 2)
            out.append(
                {
                    "kind": "rect",
                    "center_m": [float(x), float(y)],
                    "size_m": [float(size[0]), float(size[1])],
                    "angle_deg": float(rng.uniform(0, 180)),
                }
            )
    if len(out) < count:
        raise ValueError(f"random_obstacles: found room for {len(out)} of {count} obstacles on the table")
    return out


def random_free_points(rng: np.random.Generator, config: ArenaConfig, outlines: list[np.ndarray]) -> tuple:
    """A start and a goal at least 0.3 m apart, clear of every obstacle by a robot radius and 4 cm."""
    occupancy = build_map(
        outlines,
        width_m=config.table.width_m,
        height_m=config.table.height_m,
        resolution_m=0.004,
        guard_m=robot_radius_m(config) + 0.04,
    )
    free = np.argwhere(occupancy.free)
    if len(free) < 2:
        raise ValueError("Navigate: no free space left on the table for a start and a goal")
    for _ in range(200):
        a, b = (free[rng.integers(len(free), size=2)][:, ::-1] + 0.5) * occupancy.resolution_m
        if np.linalg.norm(a - b) >= 0.3:
            return tuple(a), tuple(b)
    return tuple(a), tuple(b)
