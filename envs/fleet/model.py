"""The fleet step's settings from an arena config: the twin's robot and wheels, the table, the
barrier filter's and the circle rules' settings, packed as the kernel reads them."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from envs.fleet import params as k
from stack.config.schema import ArenaConfig
from stack.kinematics import DiffDrive
from stack.occupancy import robot_radius_m
from stack.safety.barrier_settings import BarrierSettings
from stack.safety.barriers import BarrierFilter
from stack.safety.monitor import CircleRules
from twin.settings import twin_settings

SAFETY = (None, "barriers", "circle_rules", "circle_rules_barriers")
"""The filters the fleet step runs: none, the barrier certificates, the circle rules, or the
rules with the barriers under them (the names of the safety registry)."""
ACTIONS = ("velocity", "wheels")
MAP_RESOLUTION_M = 0.004
"""The tables' distance fields (the rays' and the barriers'): MultiNavigate's resolution."""


@dataclass(frozen=True, kw_only=True)
class FleetModel:
    """What the kernel needs of the config, and the episode's settings."""

    config: ArenaConfig
    action: str = "velocity"
    safety: str | None = None
    n_rays: int = 16
    max_range_m: float = 0.5
    time_limit_s: float = 60.0
    substeps: int = 4
    goal_tolerance_m: float = 0.03
    end_on_contact: bool = True

    def __post_init__(self) -> None:
        if self.action not in ACTIONS:
            raise ValueError(f"FleetNavigate: action must be one of {ACTIONS}, got {self.action!r}")
        if self.safety not in SAFETY:
            raise ValueError(f"FleetNavigate: safety must be one of {SAFETY}, got {self.safety!r}")
        if self.n_rays < 1 or self.substeps < 1:
            raise ValueError(
                f"FleetNavigate: n_rays and substeps must be at least 1, got {self.n_rays}, {self.substeps}"
            )
        if not (self.max_range_m > 0 and self.time_limit_s > 0 and self.goal_tolerance_m > 0):
            raise ValueError("FleetNavigate: max_range_m, time_limit_s and goal_tolerance_m must be positive")
        build = twin_settings(self.config).robot
        if build.wheel_radius_spread or build.motor_gain_spread or self.config.robot.units:
            raise ValueError(
                "FleetNavigate: every robot is the nominal one; the config spreads its wheels or motors "
                "(backend.twin.robot.wheel_radius_spread, backend.twin.robot.motor_gain_spread, "
                "robot.units): use the twin for those"
            )

    @property
    def drive(self) -> DiffDrive:
        return DiffDrive.from_config(self.config.robot)

    @functools.cached_property
    def step_s(self) -> float:
        """An environment step [s] (read every step: the twin's settings are built once)."""
        return self.substeps * twin_settings(self.config).physics.step_s

    @property
    def ray_angles(self) -> np.ndarray:
        return np.linspace(0.0, 2 * np.pi, self.n_rays, endpoint=False)

    @property
    def body_half_m(self) -> float:
        """Half the side of the robot's core square (the twin's box less its rounded corners)."""
        return 0.5 * self.config.robot.body_size_m - self.body_round_m

    @property
    def body_round_m(self) -> float:
        return 0.1 * self.config.robot.body_size_m

    def params(self) -> np.ndarray:
        config, robot, drive = self.config, self.config.robot, self.drive
        barrier = BarrierFilter.from_config(config, [0])
        settings: BarrierSettings = barrier.settings
        rules = config.safety.settings(CircleRules, "circle_rules")
        tau = robot.motor_time_constant_s
        out = np.zeros(k.N_PARAMS)
        values = {
            k.P_DT: twin_settings(config).physics.step_s,
            k.P_MAX_V: drive.max_speed_m_s,
            k.P_MAX_W: drive.max_turn_rad_s,
            k.P_MAX_RPM: drive.max_wheel_rpm,
            k.P_RADIUS: drive.wheel_radius_m,
            k.P_BASE: drive.wheel_base_m,
            k.P_LAG: 1.0 if tau == 0 else 1.0 - math.exp(-twin_settings(config).physics.step_s / tau),
            k.P_GRIP: 1.0 - robot.wheel_slip,
            k.P_DEAD: robot.motor_dead_band_rpm,
            k.P_HALF: self.body_half_m,
            k.P_ROUND: self.body_round_m,
            k.P_SLOP: twin_settings(config).physics.collision_slop_m,
            k.P_WIDTH: config.table.width_m,
            k.P_HEIGHT: config.table.height_m,
            k.P_TOL: self.goal_tolerance_m,
            k.P_RAY_RANGE: self.max_range_m,
            k.P_RAY_RADIUS: robot_radius_m(config),
            k.P_RES: MAP_RESOLUTION_M,
            k.P_OFFSET: settings.offset_m,
            k.P_DISTANCE: barrier.distance,
            k.P_REACH: settings.reach_m,
            k.P_GAMMA: settings.gamma,
            k.P_WHEEL_SPEED: barrier.wheel_speed,
            k.P_BARRIER_RADIUS: barrier.radius,
            k.P_BENT: settings.bent_speed_m_s,
            k.P_DELAY: barrier.delay_s,
            k.P_DIAGONAL: math.hypot(config.table.width_m, config.table.height_m),
            k.P_FRONT: rules.front_offset_m,
            k.P_REAR: rules.rear_offset_m,
            k.P_MEET: 2 * rules.circle_radius_m,
            k.P_PART: 2 * rules.circle_radius_m + rules.release_margin_m,
            k.P_LANE_REACH: 2 * robot_radius_m(config),
            k.P_MIN_GAP: rules.min_gap_m,
        }
        for index, value in values.items():
            out[index] = value
        return out

    def flags(self) -> np.ndarray:
        out = np.zeros(k.N_FLAGS, np.int64)
        out[k.F_WHEELS] = self.action == "wheels"
        out[k.F_BARRIERS] = self.safety in ("barriers", "circle_rules_barriers")
        out[k.F_RULES] = self.safety in ("circle_rules", "circle_rules_barriers")
        out[k.F_SUBSTEPS] = self.substeps
        out[k.F_END_ON_CONTACT] = self.end_on_contact
        return out
