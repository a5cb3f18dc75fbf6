"""An episode's figures, the same as a mission's report (:mod:`stack.runtime.report`).

The environments have goals, not routes: the tracking errors are the
distance to the goal and the goal's bearing from the heading. At an agent's
last step its info dict carries ``figures``: driven length, ISE of both
errors, total variation of the wheel commands, the largest heading error,
peak speeds and the number of steps.
"""

from __future__ import annotations

from dataclasses import asdict, replace
from typing import Any

import numpy as np

from stack.geometry import wrap_angle
from stack.runtime.report import tracking_figures


class EpisodeLog:
    """Per step and robot: time, pose, wheel commands, (v, w); kept in lists, cheap to append."""

    def __init__(self, n_robots: int) -> None:
        self.n = n_robots
        self._t: list[float] = []
        self._poses: list[np.ndarray] = []
        self._wheels: list[np.ndarray] = []
        self._velocity: list[np.ndarray] = []

    def add(self, t_s: float, poses: np.ndarray, wheels_rpm: np.ndarray, velocity: np.ndarray) -> None:
        """``poses`` (N, 3), ``wheels_rpm`` (N, 2) commanded (left, right), ``velocity`` (N, 2) (v, w)."""
        self._t.append(t_s)  # the callers hand over fresh arrays: kept as they are, not copied
        self._poses.append(poses)
        self._wheels.append(np.asarray(wheels_rpm).reshape(self.n, 2))
        self._velocity.append(np.asarray(velocity).reshape(self.n, 2))

    def figures(self, k: int, goal_m: np.ndarray, t_s: float, pose: np.ndarray) -> dict[str, Any]:
        """Robot ``k``'s figures towards ``goal_m`` as a plain dict, its run ending at ``t_s``
        in ``pose`` (where its last command took it; that command is held to the end)."""
        held = [self._wheels[-1][k]] if self._wheels else [np.zeros(2)]
        moving = [self._velocity[-1][k]] if self._velocity else [np.zeros(2)]
        t = np.array([*self._t, t_s])
        poses = np.array([*(p[k] for p in self._poses), pose])
        wheels = np.array([*(w[k] for w in self._wheels), *held])
        velocity = np.array([*(v[k] for v in self._velocity), *moving])
        to_goal = goal_m - poses[:, :2]
        bearing = np.arctan2(to_goal[:, 1], to_goal[:, 0])
        figures = tracking_figures(
            t,
            poses[:, :2],
            np.linalg.norm(to_goal, axis=1),
            wrap_angle(bearing - poses[:, 2]),
            wheels,
            velocity[:, 0],
            velocity[:, 1],
        )
        return asdict(replace(figures, iterations=len(self._t)))  # steps, not samples
