"""The fleet's poses as the stack knows them: arrays in the fleet's order, and their age."""

from __future__ import annotations

import math

import numpy as np

from stack.geometry import wrap_angle
from stack.perception.types import Observation


class FleetPoses:
    def __init__(self, robot_ids: list[int]) -> None:
        self.ids = list(robot_ids)
        self._index = {rid: k for k, rid in enumerate(robot_ids)}
        n = len(robot_ids)
        self.poses = np.zeros((n, 3))
        """(N, 3) the poses the loop uses: the measured ones, or those moved forward to now
        (timing.pose_prediction "now") [m, m, rad]."""
        self.measured = np.zeros((n, 3))
        """(N, 3) the last poses seen, each at its ``last_seen_s`` [m, m, rad]."""
        self.unwrapped = np.zeros(n)
        """Headings made continuous across +-pi, for plots [rad]."""
        self.last_seen_s = np.full(n, -math.inf)
        self.last_frame_s = -math.inf
        """When the last camera frame (or truth sample) arrived [s]."""

    def take_observation(self, observation: Observation, t_s: float) -> None:
        """The robots of the fleet that perception saw at ``t_s``; others are ignored."""
        for rid, pose in observation.robots.items():
            k = self._index.get(rid)
            if k is None:
                continue
            self.poses[k] = self.measured[k] = pose.x_m, pose.y_m, pose.heading_rad
            self.unwrapped[k] = (
                pose.heading_unwrapped_rad if pose.heading_unwrapped_rad is not None else pose.heading_rad
            )
            self.last_seen_s[k] = t_s

    def take_truth(self, poses: np.ndarray, t_s: float) -> None:
        """Every robot's true pose at ``t_s`` (state-feedback runs)."""
        self.poses[:] = poses
        self.measured[:] = poses
        self.unwrapped += wrap_angle(poses[:, 2] - self.unwrapped)
        self.last_seen_s[:] = t_s
        self.last_frame_s = t_s

    def seen(self, now_s: float, timeout_s: float) -> np.ndarray:
        """True where the pose is at most ``timeout_s`` old."""
        return now_s - self.last_seen_s <= timeout_s

    def never_seen(self) -> list[int]:
        return [rid for k, rid in enumerate(self.ids) if self.last_seen_s[k] == -math.inf]
