"""The reference system's inverse-kinematics controller on the offset point, for the fleet.

The point A, ``offset_m`` ahead of the axle, moves as [xA', yA'] = J(phi) [v, w]
with J = [[cos, -a sin], [sin, a cos]], so [v, w] = J^-1 K [xr - xA, yr - yA],
K = k I. Long route segments are cut into sub-segments of at most
``segment_m`` so that a far target does not make the controller over-drive
(the reference's remedy).
"""

from __future__ import annotations

from typing import Annotated

import numpy as np
from pydantic import Field

from stack.config.schema import ArenaConfig, PluginSettings
from stack.geometry import subdivide, wrap_angle


class IKSettings(PluginSettings):
    """The reference system's inverse-kinematics controller (the table `[control.ik]`)."""

    gain: Annotated[float, Field(gt=0)] = 3.0
    """k, K = k I [1/s]."""
    segment_m: Annotated[float, Field(ge=0.001, le=1)] = 0.02
    """Long route segments are cut into sub-segments of at most this length [m]."""


class InverseKinematics:
    name = "ik"
    settings_model = IKSettings

    def __init__(self, *, gain: float, offset_m: float, segment_m: float = 0.02) -> None:
        if not (gain > 0 and offset_m > 0 and segment_m > 0):
            raise ValueError(
                f"InverseKinematics needs a positive gain, offset and segment, got k = {gain}, "
                f"a = {offset_m} m, segment = {segment_m} m"
            )
        self.gain = gain
        self.offset_m = offset_m
        self.segment_m = segment_m

    @classmethod
    def from_config(cls, config: ArenaConfig, n_robots: int) -> InverseKinematics:
        ik = config.control.settings(IKSettings, cls.name)
        return cls(gain=ik.gain, offset_m=config.robot.control_offset_m, segment_m=ik.segment_m)

    def reset(self, which: np.ndarray) -> None:
        """Nothing to forget: the control law has no memory."""

    def control_point(self, poses: np.ndarray) -> np.ndarray:
        """The offset point A follows the route."""
        c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
        return poses[:, :2] + self.offset_m * np.column_stack([c, s])

    def prepare_route(self, route_m: np.ndarray) -> np.ndarray:
        return subdivide(route_m, self.segment_m)

    def step(
        self, poses: np.ndarray, targets: np.ndarray, dt_s: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
        point = poses[:, :2] + self.offset_m * np.column_stack([c, s])
        ex, ey = (targets - point).T
        v = self.gain * (c * ex + s * ey)
        w = self.gain * (-s * ex + c * ey) / self.offset_m
        bearing = np.arctan2(targets[:, 1] - poses[:, 1], targets[:, 0] - poses[:, 0])
        return v, w, np.asarray(wrap_angle(bearing - poses[:, 2]))
