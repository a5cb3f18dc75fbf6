"""A lab program in the mission's controller slot: every tick, the stack's poses, goals and
map go to the program's process as ``obs``, and what ``step`` returns, once checked
(:class:`lab.commands.CommandCheck`), is the fleet's wish, which the safety filter then
bends like any controller's. The loop is the one ``arena run`` and the console drive."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from lab.commands import CommandCheck
from lab.contract import Info, Observation, Point
from lab.program_ends import ProgramFailed
from stack.kinematics import DiffDrive
from stack.occupancy import robot_radius_m

if TYPE_CHECKING:
    from lab.process import ProgramProcess
    from stack.config.schema import ArenaConfig
    from stack.runtime.mission import Mission


@dataclass
class Halt:
    """Why the run must end at its next tick, once another thread says so (the check beside
    it on a twin server failed); "" until then."""

    reason: str = ""


class ProgramPilot:
    name = "program"
    follows_routes = False
    """The program finds its own way: a robot pushed off it has no route to rejoin."""

    def __init__(
        self,
        process: ProgramProcess,
        robot_ids: list[int],
        goals: dict[int, Point | None],
        check: CommandCheck,
        halt: Halt | None = None,
    ) -> None:
        self.process = process
        self.halt = halt or Halt()
        self.ids = robot_ids
        self.goals = goals
        self.check = check
        self.obstacles: list[list[Point]] = []
        """The surveyed obstacles' outlines in table metres (from :meth:`start` on)."""
        self._obstacles_sent: list[list[Point]] | None = None
        """The outlines the program's process was last sent (it keeps them: they go again only
        when they change; encoding them every tick was most of a step's cost)."""
        self.elapsed: Callable[[], float] = lambda: 0.0
        """Time since the run started [s]: the mission's, from :meth:`start` on."""

    @classmethod
    def for_config(
        cls, process: ProgramProcess, config: ArenaConfig, halt: Halt | None = None
    ) -> ProgramPilot:
        drive = DiffDrive.from_config(config.robot)
        ids = [r.id for r in config.scenario.robots]
        goals: dict[int, Point | None] = {
            r.id: None if r.goal_xy_m is None else (float(r.goal_xy_m[0]), float(r.goal_xy_m[1]))
            for r in config.scenario.robots
        }
        return cls(process, ids, goals, CommandCheck(ids, drive.max_speed_m_s, drive.wheel_base_m / 2), halt)

    def info(self, config: ArenaConfig) -> Info:
        table = config.table
        return Info(
            robot_ids=tuple(self.ids),
            table_m=(table.width_m, table.height_m),
            dt_s=config.timing.control_period_s or 1.0 / config.camera.fps,
            goals=self.goals,
            max_speed_m_s=self.check.wheel_speed,
            max_turn_rad_s=self.check.wheel_speed / self.check.half_base,
            robot_radius_m=robot_radius_m(config),
            goal_tolerance_m=config.control.goal_tolerance_m,
        )

    def start(self, mission: Mission) -> list[int]:
        """Once the table is surveyed: the program's process started and set up with the map,
        every robot aimed at its goal and started; returns their ids."""
        self.elapsed = mission.clock.since_start
        self.obstacles = [
            [(float(x), float(y)) for x, y in outline] for outline in mission.snapshot().obstacles
        ]
        self.process.start(steps_on_cpu=mission.clock.simulated)
        self.process.setup(self.info(mission.config).as_json())
        mission.commands.aim_all()
        return mission.commands.start_all()

    # ---------------------------------------------------- the controller contract
    def reset(self, which: np.ndarray) -> None:
        """Nothing to forget here: what the program remembers is its own."""

    def control_point(self, poses: np.ndarray) -> np.ndarray:
        """The axle's midpoint: a robot is home when it is within the goal's tolerance."""
        return poses[:, :2].copy()

    def prepare_route(self, route_m: np.ndarray) -> np.ndarray:
        """The goal alone: the program finds its own way there."""
        return np.asarray(route_m[-1:], dtype=float)

    def step(
        self, poses: np.ndarray, targets: np.ndarray, dt_s: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if self.halt.reason:
            raise ProgramFailed("halted", self.halt.reason)
        listed = poses.tolist()
        obs = Observation(
            t_s=self.elapsed(),
            dt_s=float(np.max(dt_s)),
            poses={rid: (p[0], p[1], p[2]) for rid, p in zip(self.ids, listed, strict=True)},
            goals=self.goals,
            obstacles=self.obstacles,
        )
        sent = self.process.steps > 0 and self.obstacles is self._obstacles_sent
        self._obstacles_sent = self.obstacles
        v, w = self.check(self.process.step(obs.as_json(obstacles=not sent)))
        return v, w, np.full(len(self.ids), np.nan)  # no heading setpoint: none in its plots and figures
