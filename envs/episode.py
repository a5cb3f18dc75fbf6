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
    """Per step and robot: time, pose, wheel commands, (v, w); kept as they come, cheap to
    append (an environment step's budget is tens of microseconds), and put together in
    arrays only for a robot's figures, at its episode's end."""

    def __init__(self, n_robots: int) -> None:
        self.n = n_robots
        self._t: list[float] = []
        self._poses: list[np.ndarray] = []
        self._commands: list[tuple[Any, Any, Any, Any]] = []

    def add(
        self,
        t_s: float,
        poses: np.ndarray,
        left_rpm: np.ndarray | float,
        right_rpm: np.ndarray | float,
        v_m_s: np.ndarray | float,
        w_rad_s: np.ndarray | float,
    ) -> None:
        """``poses`` (N, 3); the wheel commands sent [RPM] and their (v [m/s], w [rad/s]),
        each (N,), or a float for one robot. The callers hand over fresh values: kept as
        they are, not copied."""
        self._t.append(t_s)
        self._poses.append(poses)
        self._commands.append((left_rpm, right_rpm, v_m_s, w_rad_s))

    def figures(self, k: int, goal_m: np.ndarray, t_s: float, pose: np.ndarray) -> dict[str, Any]:
        """Robot ``k``'s figures towards ``goal_m`` as a plain dict, its run ending at ``t_s``
        in ``pose`` (where its last command took it; that command is held to the end)."""
        commands = np.array(self._commands, dtype=float)  # (T, 4), or (T, 4, N) for arrays
        commands = (commands[:, :, k] if commands.ndim == 3 else commands).reshape(-1, 4)
        held = commands[-1:] if len(commands) else np.zeros((1, 4))
        commands = np.vstack([commands, held])
        wheels, velocity = commands[:, :2], commands[:, 2:]
        t = np.array([*self._t, t_s])
        poses = np.array([*(p[k] for p in self._poses), pose])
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
