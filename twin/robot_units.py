"""How each of the twin's robots is built: its wheels' radii and its motors' gains, as
``[robot.units]`` gives them, else drawn about the nominal robot with the spreads of
``[backend.twin.robot]``.

Real robots of one design differ: a wheel a tenth of a millimetre larger, a motor
a few percent stronger, and the robot curves where its commands say straight,
which its controller must correct. Drawn from the run's seed, every run of a
seed builds the same fleet.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from stack.config.schema import RobotConfig
from twin.settings import RobotBuild

LIMIT_SIGMAS = 3.0
"""Draws are clipped to this many spreads about the nominal value."""


@dataclass(frozen=True)
class FleetBuild:
    wheel_radius_m: np.ndarray
    """(N, 2) left and right wheel radii [m], in the order of the robot ids given."""
    motor_gain: np.ndarray
    """(N, 2) fraction of a setpoint each wheel's motor reaches."""


def build_fleet(
    robot: RobotConfig, build: RobotBuild, ids: Sequence[int], rng: np.random.Generator
) -> FleetBuild:
    """Each robot's wheels and motors. Every robot draws its numbers whether or not
    ``robot.units`` sets them, so setting one robot changes no other robot's draw; a spread
    of zero draws nothing (a fleet without variation leaves ``rng`` as it was)."""
    n = len(ids)
    radius = robot.wheel_radius_m * (1 + _spread(rng, build.wheel_radius_spread, n))
    gain = 1 + _spread(rng, build.motor_gain_spread, n)
    for i, robot_id in enumerate(ids):
        unit = robot.units.get(str(robot_id))
        if unit is None:
            continue
        if unit.wheel_radius_m is not None:
            radius[i] = unit.wheel_radius_m
        if unit.motor_gain is not None:
            gain[i] = unit.motor_gain
    return FleetBuild(radius, gain)


def _spread(rng: np.random.Generator, spread: float, n: int) -> np.ndarray:
    if spread == 0:
        return np.zeros((n, 2))
    draw = rng.standard_normal((n, 2))
    return spread * np.clip(draw, -LIMIT_SIGMAS, LIMIT_SIGMAS)
