"""The fleet's state as arrays, and its step: every table's robots, obstacles and maps, moved
by one call of :func:`envs.fleet.step_kernel.step_tables`."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from envs.fleet.contact_kernel import NEVER
from envs.fleet.model import FleetModel
from envs.fleet.params import P_HEIGHT, P_RAY_RADIUS, P_RAY_RANGE, P_WIDTH
from envs.fleet.scan_kernel import scan_tables
from envs.fleet.scenes import MAX_CIRCLES, MAX_PIECES, MAX_VERTICES, TableScene
from envs.fleet.step_kernel import step_tables


@dataclass
class StepResult:
    """One step's outcome per robot: the observations new each step, the other arrays the
    engine's own, which the next step overwrites (copy what is kept)."""

    observations: np.ndarray
    rewards: np.ndarray
    new_contacts: np.ndarray
    reached: np.ndarray


class FleetEngine:
    """``tables`` tables of ``robots_per_table`` robots; robot r on table r // N."""

    def __init__(self, model: FleetModel, tables: int, robots_per_table: int) -> None:
        if tables < 1 or robots_per_table < 1:
            raise ValueError(f"FleetNavigate: {tables} tables of {robots_per_table} robots")
        self.model = model
        self.tables, self.n = tables, robots_per_table
        total = tables * robots_per_table
        self.total = total
        table = model.config.table
        self.params = model.params()
        self.flags = model.flags()
        self.angles = model.ray_angles
        rows = round(table.height_m / 0.004)
        cols = round(table.width_m / 0.004)
        self.poses = np.zeros((total, 3))
        self.headings = np.zeros((total, 2))
        """Each robot's heading's cosine and sine (the step's barriers take them as the step before
        left them, or as :meth:`place` set them)."""
        self.vel = np.zeros((total, 3))
        self.wheels = np.zeros((total, 2))
        self.targets = np.zeros((total, 2))
        self.goals = np.zeros((total, 2))
        self.distance = np.zeros(total)
        self.q_last = np.zeros((total, 2))
        self.last_v = np.zeros(total)
        self.circles = np.zeros((tables, MAX_CIRCLES, 3))
        self.n_circles = np.zeros(tables, np.int64)
        self.polys = np.zeros((tables, MAX_PIECES, MAX_VERTICES, 2))
        self.n_verts = np.ones((tables, MAX_PIECES), np.int64)
        self.n_polys = np.zeros(tables, np.int64)
        self.bounds = np.zeros((tables, MAX_PIECES, 3))
        self.clearances = np.zeros((tables, rows, cols), np.float32)
        self.touch_robot = np.full((total, robots_per_table), NEVER, np.int64)
        self.touch_wall = np.full((total, 4), NEVER, np.int64)
        self.touch_circle = np.full((total, MAX_CIRCLES), NEVER, np.int64)
        self.touch_poly = np.full((total, MAX_PIECES), NEVER, np.int64)
        self.engaged = np.zeros((total, robots_per_table, 2, 2), bool)
        self.side_latched = np.zeros((total, robots_per_table), bool)
        self.exempt = np.zeros((total, robots_per_table), bool)
        self.tick = 0
        self.time_left = np.ones(total)
        self._out = StepResult(
            np.zeros((total, 6 + model.n_rays), np.float32),
            np.zeros(total),
            np.zeros(total, np.int64),
            np.zeros(total, bool),
        )
        self.ranges = np.zeros((total, model.n_rays))

    def robots_of(self, t: int) -> slice:
        return slice(t * self.n, (t + 1) * self.n)

    def load(self, t: int, scene: TableScene) -> None:
        """Table t's new episode: its obstacles, its map and every robot at its start."""
        if scene.clearance.shape != self.clearances.shape[1:]:
            raise ValueError(
                f"FleetNavigate: a map of {scene.clearance.shape}, "
                f"the tables' are {self.clearances.shape[1:]}"
            )
        self.n_circles[t] = len(scene.circles)
        self.circles[t, : len(scene.circles)] = scene.circles
        self.n_polys[t] = len(scene.pieces)
        for k, piece in enumerate(scene.pieces):
            self.polys[t, k, : len(piece)] = piece
            self.n_verts[t, k] = len(piece)
            centre = piece.mean(axis=0)
            self.bounds[t, k] = (*centre, np.hypot(*(piece - centre).T).max())
        self.clearances[t] = scene.clearance
        mine = self.robots_of(t)
        self.touch_circle[mine] = NEVER
        self.touch_poly[mine] = NEVER
        self.engaged[mine] = False
        self.side_latched[mine] = False
        self.exempt[mine] = False
        for a in range(self.n):
            self.place(t * self.n + a, scene.starts[a], scene.goals[a])

    def place(self, r: int, start: np.ndarray, goal: np.ndarray) -> None:
        """Robot r at rest at ``start`` (x, y, heading), its wheels stopped, sent to ``goal``."""
        self.poses[r] = start
        self.headings[r] = math.cos(self.poses[r, 2]), math.sin(self.poses[r, 2])  # libm's, as the kernels'
        self.vel[r] = 0.0
        self.wheels[r] = self.targets[r] = 0.0
        self.q_last[r] = 0.0
        self.last_v[r] = 0.0
        self.goals[r] = goal
        self.distance[r] = float(np.hypot(*(self.poses[r, :2] - goal)))
        self.touch_robot[r] = NEVER
        self.touch_robot[self.robots_of(r // self.n), r % self.n] = NEVER
        self.touch_wall[r] = NEVER
        self.touch_circle[r] = NEVER
        self.touch_poly[r] = NEVER

    def step(self, actions: np.ndarray, active: np.ndarray) -> StepResult:
        out = self._out
        out.observations = np.empty_like(out.observations)  # the caller's to keep, uncopied
        step_tables(
            self.poses,
            self.headings,
            self.vel,
            self.wheels,
            self.targets,
            np.ascontiguousarray(actions, dtype=np.float64).reshape(self.total, 2),
            np.ascontiguousarray(active, dtype=bool),
            self.goals,
            self.distance,
            self.q_last,
            self.last_v,
            self.circles,
            self.n_circles,
            self.polys,
            self.n_verts,
            self.n_polys,
            self.bounds,
            self.clearances,
            self.touch_robot,
            self.touch_wall,
            self.touch_circle,
            self.touch_poly,
            self.engaged,
            self.side_latched,
            self.exempt,
            self.tick,
            self.params,
            self.flags,
            self.angles,
            self.time_left,
            out.rewards,
            out.new_contacts,
            out.reached,
            self.ranges,
            out.observations,
        )
        self.tick += self.model.substeps
        return out

    def observe(self) -> np.ndarray:
        """Every robot's observation as it stands (after placing robots), without a step."""
        from envs.observation import state_observations

        scan_tables(
            self.poses,
            self.angles,
            self.circles,
            self.n_circles,
            self.polys,
            self.n_verts,
            self.n_polys,
            self.bounds,
            self.params[P_WIDTH],
            self.params[P_HEIGHT],
            self.params[P_RAY_RANGE],
            self.params[P_RAY_RADIUS],
            self.ranges,
        )
        drive = self.model.drive
        config = self.model.config
        return state_observations(
            self.poses,
            self.vel,
            self.goals,
            self.ranges,
            max_speed_m_s=drive.max_speed_m_s,
            max_turn_rad_s=drive.max_turn_rad_s,
            diagonal_m=float(np.hypot(config.table.width_m, config.table.height_m)),
            time_left_fraction=self.time_left,
            max_range_m=self.model.max_range_m,
        )
