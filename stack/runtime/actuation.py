"""The last steps of a tick, from the (v, w) wanted to the wheels: the same code for the
mission's tick and the environments' step.

- **shaping**: an environment's actions, each in [-1, 1] (clipped), scale to the robot's top
  speed and turn rate (a velocity action), or to the wheels' limit (a wheel action); the
  mission's controller and its operator ask in m/s and rad/s already;
- **safety**: the filter, where there is one, maps (poses, v, w, active, t) to safe
  (v, w) and the holds it has open (it alone owns them);
- **saturation**: (v, w) -> wheel RPM, both wheels of a robot scaled by the same factor so
  that neither exceeds the limit (the curvature is kept).

Fleets pass (N,) arrays; one robot with no filter passes floats (:meth:`Actuation.wheels`
takes the floats' path of :class:`~stack.kinematics.DiffDrive`, a fifth of the cost of arrays
of one: an environment's step has tens of microseconds).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from stack.kinematics import DiffDrive
    from stack.safety.base import SafetyFilter
    from stack.safety.holds import Hold

ACTION_KINDS = ("velocity", "wheels")
"""What an environment's action in [-1, 1]^2 means: (v, w) over their limits, or the wheels'
RPM over theirs."""


@dataclass(frozen=True, slots=True)
class WheelStep:
    """What one step sends: the (v, w) the filter let through, and the saturated wheels."""

    v_m_s: np.ndarray
    w_rad_s: np.ndarray
    left_rpm: np.ndarray
    right_rpm: np.ndarray
    holds: dict[int, Hold]
    """The filter's open holds, by robot id (none without a filter)."""


class Actuation:
    def __init__(
        self, drive: DiffDrive, safety: SafetyFilter | None = None, *, action: str = "velocity"
    ) -> None:
        if action not in ACTION_KINDS:
            raise ValueError(f"action must be one of {ACTION_KINDS}, got {action!r}")
        self.drive = drive
        self.safety = safety
        self.action = action
        self.max_speed_m_s = drive.max_speed_m_s
        self.max_turn_rad_s = drive.max_turn_rad_s

    # -------------------------------------------------------------- shaping
    def velocities(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N, 2) velocity actions in [-1, 1] (clipped, in place) -> (v [m/s], w [rad/s])."""
        np.clip(actions, -1.0, 1.0, out=actions)
        return actions[:, 0] * self.max_speed_m_s, actions[:, 1] * self.max_turn_rad_s

    def of_actions(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N, 2) actions of this actuation's kind, no filter -> saturated (left, right) [RPM]."""
        if self.action == "velocity":
            return self.wheels(*self.velocities(actions))
        np.clip(actions, -1.0, 1.0, out=actions)
        limit = self.drive.max_wheel_rpm
        return actions[:, 0] * limit, actions[:, 1] * limit

    def of_action(self, first: float, second: float) -> tuple[float, float]:
        """One robot's action (two floats, clipped to [-1, 1]), no filter -> (left, right) [RPM]."""
        first, second = min(max(first, -1.0), 1.0), min(max(second, -1.0), 1.0)
        if self.action == "velocity":
            return self.wheels(first * self.max_speed_m_s, second * self.max_turn_rad_s)
        limit = self.drive.max_wheel_rpm
        return first * limit, second * limit

    # ------------------------------------------------------ safety, wheels
    def wheels(self, v: Any, w: Any) -> tuple[Any, Any]:
        """(v [m/s], w [rad/s]) -> saturated (left, right) wheel speeds [RPM]; arrays or floats."""
        drive = self.drive
        return drive.saturate(*drive.wheel_rpm(v, w))

    def __call__(
        self,
        poses: np.ndarray,
        v: np.ndarray,
        w: np.ndarray,
        active: np.ndarray,
        t_s: float,
        **context: np.ndarray | None,
    ) -> WheelStep:
        """The wanted (v, w) of (N, 3) ``poses`` through the filter (``active``, ``t_s`` and
        ``context``, its ``seen``, ``reachable``, ``yielding``, are the filter's), then
        saturated. A robot that is to stand asks (0, 0)."""
        holds: dict[int, Hold] = {}
        if self.safety is not None:
            v, w, holds = self.safety(poses, v, w, active, t_s, **context)
        left, right = self.wheels(v, w)
        return WheelStep(v, w, left, right, holds)
