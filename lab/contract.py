"""The contract between the lab and a program, as the program sees it and as it goes over the
wire between the two processes.

A program is a Python file with ``step(obs)`` and, optionally, ``setup(info)``::

    def setup(info):   # info.robot_ids, info.table_m, info.dt_s, info.goals, info.limits
        ...

    def step(obs):     # every control tick: obs.t_s, obs.dt_s, obs.poses, obs.goals, obs.obstacles
        return {robot_id: (v_m_s, w_rad_s)}   # a robot left out is stopped

Poses are ``(x_m, y_m, heading_rad)`` in table metres (origin at a corner, x along the
long edge, heading counter-clockwise from x); goals ``(x_m, y_m)`` or None; obstacles
polygons, each a list of ``(x_m, y_m)``. Messages are JSON lines (never pickle: the lab
must not run what a program's process sends it). A step's message carries the obstacles
only when they changed (the first step's does): the program's process keeps the last it
was sent, and the program sees them every step.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from lab.confinement import Limits

Point = tuple[float, float]
Pose = tuple[float, float, float]


@dataclass(frozen=True)
class Info:
    """What ``setup(info)`` is given, once, before the first step."""

    robot_ids: tuple[int, ...]
    table_m: tuple[float, float]
    """(width, height) of the table [m]."""
    dt_s: float
    """The control period [s]."""
    goals: dict[int, Point | None]
    max_speed_m_s: float
    """The fastest a robot drives straight (both wheels at their limit), turning not at all
    [m/s]. Each of these two is the most alone: a command is within the wheels when
    ``abs(v) / max_speed_m_s + abs(w) / max_turn_rad_s <= 1`` (one past it is scaled down to
    it, keeping its curvature, and the check warns)."""
    max_turn_rad_s: float
    """The fastest it turns on the spot, going nowhere [rad/s]."""
    robot_radius_m: float
    """The circle a robot sweeps turning on the spot [m]."""
    goal_tolerance_m: float
    """A robot is at its goal within this distance of it [m]."""
    limits: Limits | None = None
    """The program's own limits (its step's time budget, its memory, its scratch's room...),
    as its process applies them; filled in by that process, not sent over the wire."""

    def as_json(self) -> dict[str, Any]:
        return {
            "robot_ids": list(self.robot_ids),
            "table_m": list(self.table_m),
            "dt_s": self.dt_s,
            "goals": [[rid, goal] for rid, goal in self.goals.items()],
            "max_speed_m_s": self.max_speed_m_s,
            "max_turn_rad_s": self.max_turn_rad_s,
            "robot_radius_m": self.robot_radius_m,
            "goal_tolerance_m": self.goal_tolerance_m,
        }

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> Info:
        return cls(
            robot_ids=tuple(data["robot_ids"]),
            table_m=(data["table_m"][0], data["table_m"][1]),
            dt_s=data["dt_s"],
            goals={rid: None if goal is None else (goal[0], goal[1]) for rid, goal in data["goals"]},
            max_speed_m_s=data["max_speed_m_s"],
            max_turn_rad_s=data["max_turn_rad_s"],
            robot_radius_m=data["robot_radius_m"],
            goal_tolerance_m=data["goal_tolerance_m"],
        )


@dataclass(frozen=True)
class Observation:
    """What ``step(obs)`` is given every control tick."""

    t_s: float
    """Time since the run started [s]."""
    dt_s: float
    """Time since the last step [s]."""
    poses: dict[int, Pose]
    """Each robot's pose as the controllers get it: by default moved to when this step's command
    reaches the robot (``timing.pose_prediction``, :mod:`stack.runtime.prediction`)."""
    goals: dict[int, Point | None]
    obstacles: list[list[Point]]

    def as_json(self, *, obstacles: bool = True) -> dict[str, Any]:
        """The message; without the obstacles if ``obstacles`` is False (they did not change)."""
        data: dict[str, Any] = {
            "t_s": self.t_s,
            "dt_s": self.dt_s,
            "poses": [[rid, pose] for rid, pose in self.poses.items()],
            "goals": [[rid, goal] for rid, goal in self.goals.items()],
        }
        if obstacles:
            data["obstacles"] = self.obstacles
        return data

    @classmethod
    def from_json(cls, data: dict[str, Any], last: Observation | None = None) -> Observation:
        """The observation of a message; a message without obstacles keeps ``last``'s."""
        if "obstacles" in data or last is None:
            obstacles = [[(x, y) for x, y in polygon] for polygon in data.get("obstacles", [])]
        else:
            obstacles = last.obstacles
        return cls(
            t_s=data["t_s"],
            dt_s=data["dt_s"],
            poses={rid: (p[0], p[1], p[2]) for rid, p in data["poses"]},
            goals={rid: None if goal is None else (goal[0], goal[1]) for rid, goal in data["goals"]},
            obstacles=obstacles,
        )
