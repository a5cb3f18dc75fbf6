"""A go-to-point controller: turn towards the target, drive when facing it.

The whole fleet is driven at once over (N, ...) arrays. Registered as ``"go_to_point":
"go_to_point:GoToPoint"`` it is ``control.controller = "go_to_point"`` in a config and
``arena run --controller go_to_point``; its settings are the config's
``[control.go_to_point]`` table, checked against :class:`GoToPointSettings`.
"""

from __future__ import annotations

from typing import Annotated

import numpy as np
from pydantic import Field

from stack.config.schema import ArenaConfig, PluginSettings


class GoToPointSettings(PluginSettings):
    top_speed_m_s: Annotated[float, Field(gt=0, le=1)] = 0.032
    speed_gain: Annotated[float, Field(gt=0)] = 3.0
    """Forward speed per metre to the target [1/s]."""
    turn_gain: Annotated[float, Field(gt=0)] = 7.448
    """Turn rate per radian of heading error [1/s]."""


class GoToPoint:
    name = "go_to_point"
    settings_model = GoToPointSettings

    def __init__(self, n_robots: int, top_speed_m_s: float, speed_gain: float, turn_gain: float) -> None:
        self.n = n_robots
        self.top_speed_m_s = top_speed_m_s
        self.speed_gain = speed_gain
        """Forward speed per metre to the target [1/s]."""
        self.turn_gain = turn_gain
        """Turn rate per radian of heading error [1/s]."""

    @classmethod
    def from_config(cls, config: ArenaConfig, n_robots: int) -> GoToPoint:
        own = config.control.settings(GoToPointSettings, cls.name)
        return cls(n_robots, own.top_speed_m_s, own.speed_gain, own.turn_gain)

    def reset(self, which: np.ndarray) -> None:
        """Nothing to forget: the controller has no memory."""

    def control_point(self, poses: np.ndarray) -> np.ndarray:
        return poses[:, :2]

    def prepare_route(self, route_m: np.ndarray) -> np.ndarray:
        return route_m

    def step(
        self, poses: np.ndarray, targets: np.ndarray, dt_s: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        to_target = targets - poses[:, :2]
        bearing = np.arctan2(to_target[:, 1], to_target[:, 0])
        error = np.angle(np.exp(1j * (bearing - poses[:, 2])))
        distance = np.hypot(to_target[:, 0], to_target[:, 1])
        facing = np.clip(np.cos(error), 0.0, None) ** 4  # drive only when roughly facing it
        v = np.minimum(self.top_speed_m_s, self.speed_gain * distance) * facing
        w = self.turn_gain * error
        return v, w, error
