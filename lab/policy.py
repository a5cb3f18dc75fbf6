"""Trained policies in the lab: an ONNX model and its manifest, run as a lab program.

A policy trained on ``Navigate-v0``, ``MultiNavigate-v0`` or ``FleetNavigate-v0`` is a file
``policy.onnx`` with a manifest ``policy.toml`` beside it (same stem), which names the
environment and the settings of its observation::

    env = "Navigate-v0"        # or "MultiNavigate-v0", "FleetNavigate-v0"
    n_rays = 16
    max_range_m = 0.5
    time_limit_s = 30.0

:class:`OnnxPolicy` is the program the lab's child process runs in its place (confined as a
Python program is): every tick it builds the environment's observation of each robot that
has a goal and is not yet at it, from the stack's poses and surveyed obstacles
(:func:`envs.observation.state_observations`, with the environment's rays), runs the
model on them as one batch, and turns its actions into (v, w) as the environment does
(fractions of the top speed and turn rate, scaled down together past a wheel's limit).
A robot at its goal (within the lab's tolerance, ``info.goal_tolerance_m``) is left out, so
stopped: the environment ends its episode there.

The observation differs from training in two ways, both the table's: the poses are the
camera's, and the velocities are the poses' differences over the tick (the environment
reads the physics' own).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from lab.contract import Info, Observation
    from stack.occupancy import OccupancyMap

ENVS = ("Navigate-v0", "MultiNavigate-v0", "FleetNavigate-v0")
"""The environments a policy may be trained on. MultiNavigate's rays also see the robots, and
FleetNavigate's robots see what MultiNavigate's do (its batched engine builds the same
observation): the lab builds either's alike."""
SEE_ROBOTS = ("MultiNavigate-v0", "FleetNavigate-v0")
MAP_RESOLUTION_M = 0.004
"""The distance field the rays are cast in: the environments' resolution."""


class PolicyError(ValueError):
    """A policy's manifest or model is not one the lab can run; the message says which part."""


@dataclass(frozen=True)
class PolicyManifest:
    env: str
    n_rays: int = 16
    max_range_m: float = 0.5
    time_limit_s: float = 30.0
    """The training episodes' limit: the observation's time left counts down over it [s]."""

    def __post_init__(self) -> None:
        if self.env not in ENVS:
            raise PolicyError(f"env: {self.env!r}, expected one of {', '.join(ENVS)}")
        if not (isinstance(self.n_rays, int) and 1 <= self.n_rays <= 360):
            raise PolicyError(f"n_rays: {self.n_rays!r}, expected a whole number from 1 to 360")
        for name in ("max_range_m", "time_limit_s"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise PolicyError(f"{name}: {value!r}, expected a positive number")

    @property
    def sees_robots(self) -> bool:
        return self.env in SEE_ROBOTS

    @property
    def observation_size(self) -> int:
        return 6 + self.n_rays

    @classmethod
    def parse(cls, text: str, source: str = "the manifest") -> PolicyManifest:
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise PolicyError(f"{source}: not TOML ({exc})") from None
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise PolicyError(
                f"{source}: unknown key(s) {', '.join(unknown)}; known: {', '.join(sorted(known))}"
            )
        if "env" not in data:
            raise PolicyError(f"{source}: no env (the environment it was trained on: {', '.join(ENVS)})")
        try:
            return cls(**data)
        except PolicyError as exc:
            raise PolicyError(f"{source}: {exc}") from None

    @classmethod
    def beside(cls, model: Path) -> PolicyManifest:
        """The manifest of ``model``: the TOML file of the same stem in its folder."""
        path = manifest_path(model)
        if not path.is_file():
            raise PolicyError(f"no manifest {path.name} beside {model.name} (it names the environment)")
        return cls.parse(path.read_text(), path.name)

    @classmethod
    def for_env(cls, env: Any) -> PolicyManifest:
        """The manifest of a policy trained on ``env`` (a Navigate, a MultiNavigate, or a
        FleetNavigate vector environment)."""
        env = getattr(env, "unwrapped", env)
        model = getattr(env, "model", None)  # FleetNavigate's settings are its model's
        if model is not None:
            name, action, settings = "FleetNavigate-v0", model.action, model
        else:
            name = "MultiNavigate-v0" if hasattr(env, "possible_agents") else "Navigate-v0"
            action, settings = getattr(env, "action_kind", "velocity"), env
        if getattr(env, "observation_kind", "state") != "state" or action != "velocity":
            raise PolicyError("the lab runs policies of state observations and velocity actions")
        return cls(
            env=name,
            n_rays=settings.n_rays,
            max_range_m=settings.max_range_m,
            time_limit_s=settings.time_limit_s,
        )

    def dumps(self) -> str:
        return "".join(f"{key} = {value!r}\n".replace("'", '"') for key, value in asdict(self).items())


def manifest_path(model: Path) -> Path:
    return model.with_suffix(".toml")


class OnnxPolicy:
    """An ONNX policy with the lab program's ``setup(info)`` and ``step(obs)``."""

    def __init__(self, model: Path, manifest: PolicyManifest) -> None:
        import onnxruntime

        self.manifest = manifest
        options = onnxruntime.SessionOptions()
        options.intra_op_num_threads = options.inter_op_num_threads = 1  # a batch of a few rows
        options.execution_mode = onnxruntime.ExecutionMode.ORT_SEQUENTIAL
        try:
            self.session = onnxruntime.InferenceSession(
                str(model), options, providers=["CPUExecutionProvider"]
            )
        except Exception as exc:  # onnxruntime's own error types are not importable as such
            raise PolicyError(f"{model.name} is not an ONNX model onnxruntime can load: {exc}") from None
        inputs, outputs = self.session.get_inputs(), self.session.get_outputs()
        if len(inputs) != 1 or not outputs:
            raise PolicyError(f"{model.name}: expected one input (the observation), has {len(inputs)}")
        self.input = inputs[0].name
        width = inputs[0].shape[-1] if inputs[0].shape else None
        if isinstance(width, int) and width != manifest.observation_size:
            raise PolicyError(
                f"{model.name} takes observations of {width} numbers; {manifest.env} with "
                f"n_rays = {manifest.n_rays} gives {manifest.observation_size}"
            )
        self.angles = np.linspace(0.0, 2 * np.pi, manifest.n_rays, endpoint=False)
        self._map: OccupancyMap | None = None
        self._obstacles: list[list[tuple[float, float]]] | None = None
        self._last: np.ndarray | None = None

    @classmethod
    def load(cls, model: Path) -> OnnxPolicy:
        return cls(model, PolicyManifest.beside(model))

    def setup(self, info: Info) -> None:
        """Keeps the table's figures, and runs every step's parts once (the map, the rays, the
        observation, the model): their first-call costs fall in the setup's budget, not the
        first step's."""
        from lab.contract import Observation

        self.info = info
        x, y = info.table_m[0] / 2, info.table_m[1] / 2
        self.step(Observation(0.0, info.dt_s, {0: (x, y, 0.0)}, {0: (x + 0.1, y)}, []))
        self._last = None

    def actions(self, observations: np.ndarray) -> np.ndarray:
        """The model's actions for (N, 6 + R) observations, clipped to [-1, 1] as the
        environments clip them."""
        out = self.session.run(None, {self.input: observations.astype(np.float32, copy=False)})[0]
        return np.clip(np.asarray(out, dtype=np.float64).reshape(len(observations), -1)[:, :2], -1.0, 1.0)

    def observe(self, obs: Observation) -> tuple[list[int], np.ndarray]:
        """The robots to drive (those with a goal, not yet at it) and their (N, 6 + R)
        observations, as the environment would build them."""
        from envs.observation import state_observations

        ids = list(obs.poses)
        poses = np.array([obs.poses[rid] for rid in ids], dtype=np.float64).reshape(-1, 3)
        velocities = self._velocities(poses, obs.dt_s)
        goals = np.array([obs.goals.get(rid) or (np.nan, np.nan) for rid in ids], dtype=np.float64)
        goals = goals.reshape(-1, 2)
        with np.errstate(invalid="ignore"):
            active = np.flatnonzero(np.hypot(*(goals - poses[:, :2]).T) > self.info.goal_tolerance_m)
        info = self.info
        features = state_observations(
            poses[active],
            velocities[active],
            goals[active],
            self._ranges(poses, active, obs.obstacles),
            max_speed_m_s=info.max_speed_m_s,
            max_turn_rad_s=info.max_turn_rad_s,
            diagonal_m=math.hypot(*info.table_m),
            time_left_fraction=1.0 - obs.t_s / self.manifest.time_limit_s,
            max_range_m=self.manifest.max_range_m,
        )
        return [ids[k] for k in active], features

    def step(self, obs: Observation) -> dict[int, tuple[float, float]]:
        from stack.kinematics import within_wheels

        ids, features = self.observe(obs)
        if not ids:
            return {}
        action = self.actions(features)
        info = self.info
        v, w, _ = within_wheels(
            action[:, 0] * info.max_speed_m_s,
            action[:, 1] * info.max_turn_rad_s,
            info.max_speed_m_s,
            info.max_speed_m_s / info.max_turn_rad_s,  # half the wheel base
        )
        return {rid: (float(v[i]), float(w[i])) for i, rid in enumerate(ids)}

    def _velocities(self, poses: np.ndarray, dt_s: float) -> np.ndarray:
        """World-frame (vx, vy, w) from the poses' change since the last tick."""
        last, self._last = self._last, poses.copy()
        if last is None or last.shape != poses.shape or dt_s <= 0:
            return np.zeros_like(poses)
        change = poses - last
        change[:, 2] = (change[:, 2] + np.pi) % (2 * np.pi) - np.pi
        return change / dt_s

    def _ranges(
        self, poses: np.ndarray, active: np.ndarray, obstacles: list[list[tuple[float, float]]]
    ) -> np.ndarray:
        from stack.perception.rays import cast_fleet_rays, cast_rays

        m = self.manifest
        if len(active) == 0:
            return np.empty((0, m.n_rays))
        occupancy = self._occupancy(obstacles)
        if m.sees_robots:
            return cast_fleet_rays(occupancy, poses, self.angles, m.max_range_m, self.info.robot_radius_m)[
                active
            ]
        return np.stack(
            [cast_rays(occupancy, poses[k, :2], poses[k, 2], self.angles, m.max_range_m) for k in active]
        )

    def _occupancy(self, obstacles: list[list[tuple[float, float]]]) -> OccupancyMap:
        """The surveyed obstacles' distance field, built again only when they change."""
        if self._map is None or (obstacles is not self._obstacles and obstacles != self._obstacles):
            from stack.occupancy import build_map

            width, height = self.info.table_m
            outlines = [np.asarray(polygon, dtype=np.float64) for polygon in obstacles if len(polygon) >= 3]
            self._map = build_map(
                outlines, width_m=width, height_m=height, resolution_m=MAP_RESOLUTION_M, guard_m=0.0
            )
            self._obstacles = obstacles
        return self._map
