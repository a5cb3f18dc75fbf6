"""A safety filter that keeps a robot from driving on towards another robot ahead of it.

A held robot may still turn (its reason, :data:`AHEAD`, stops forward motion only), so it
drives on once it faces away; two robots that meet head on both wait (safe, not live:
the shipped ``circle_rules`` resolve that by priority and replanning).

Every filter inherits the watchdogs (a stale pose or a robot the radio cannot reach is
held) and the hold book; it writes only :meth:`rules`. Registered as ``"keep_distance":
"keep_distance:KeepDistance"`` it is ``safety.filter = "keep_distance"`` in a config and
``arena run --safety keep_distance``; its settings are the config's
``[safety.keep_distance]`` table, checked against :class:`KeepDistanceSettings`; the
reason it holds robots for is declared beside its rules, and the console colours such holds
by it.
"""

from __future__ import annotations

from typing import Annotated

import numpy as np
from pydantic import Field

from stack.config.schema import ArenaConfig, PluginSettings
from stack.safety.base import SafetyFilter
from stack.safety.holds import HoldReason


class KeepDistanceSettings(PluginSettings):
    distance_m: Annotated[float, Field(gt=0, le=1)] = 0.09
    """Another robot's centre closer than this, and ahead, stops the robot [m]."""


AHEAD = HoldReason("ahead", "another robot is ahead within the distance", "#d8b000", stops=False)


class KeepDistance(SafetyFilter):
    name = "keep_distance"
    settings_model = KeepDistanceSettings
    hold_reasons = (AHEAD,)

    def __init__(self, robot_ids: list[int], distance_m: float) -> None:
        super().__init__(robot_ids)
        self.distance_m = distance_m
        """Another robot's centre closer than this, and ahead, stops the robot [m]."""

    @classmethod
    def from_config(cls, config: ArenaConfig, robot_ids: list[int]) -> KeepDistance:
        return cls(robot_ids, config.safety.settings(KeepDistanceSettings, cls.name).distance_m)

    def rules(
        self, poses: np.ndarray, seen: np.ndarray, active: np.ndarray, t_s: float
    ) -> dict[int, tuple[HoldReason, set[int]]]:
        offsets = poses[None, :, :2] - poses[:, None, :2]  # [k, j]: from robot k to robot j
        distance = np.hypot(offsets[..., 0], offsets[..., 1])
        heading = np.stack([np.cos(poses[:, 2]), np.sin(poses[:, 2])], axis=1)
        ahead = np.einsum("kjd,kd->kj", offsets, heading) > 0
        near = (distance < self.distance_m) & ahead & seen[None, :]
        np.fill_diagonal(near, False)
        return {
            int(k): (AHEAD, {int(self.ids[j]) for j in np.flatnonzero(near[k])})
            for k in np.flatnonzero(active & near.any(axis=1))
        }
