"""The contract of a controller in the registry.

A controller drives the whole fleet at once over (N, ...) arrays and owns its
memory (a PID's integral, the turn-in-place latch): one instance serves every
robot, built by ``from_config(config, n_robots)``. The mission calls, per
robot and route, :meth:`prepare_route` then :meth:`reset`; per tick
:meth:`control_point` (the point that follows the route, for waypoint
bookkeeping) and :meth:`step`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

if TYPE_CHECKING:
    import numpy as np

    from stack.config.schema import ArenaConfig


class Steering(Protocol):
    """What the mission asks of whatever steers the fleet: a registry's controller, or one
    built elsewhere (a lab program's pilot)."""

    name: str

    def reset(self, which: np.ndarray) -> None:
        """Forget the memory of these robots (index array or mask): a new target, a stop."""
        ...

    def control_point(self, poses: np.ndarray) -> np.ndarray:
        """(N, 2) points that follow the routes, for (N, 3) poses [m, m, rad]."""
        ...

    def prepare_route(self, route_m: np.ndarray) -> np.ndarray:
        """The waypoints this controller follows for a planned (K, 2) route."""
        ...

    def step(
        self, poses: np.ndarray, targets: np.ndarray, dt_s: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(v [m/s], w [rad/s], heading error [rad]) for (N, 3) poses and (N, 2) targets,
        ``dt_s`` the measured time since each robot's last step."""
        ...


class Controller(Steering, Protocol):
    """A controller of the registry."""

    name: str
    """The registry name ("pid", "ik")."""

    @classmethod
    def from_config(cls, config: ArenaConfig, n_robots: int) -> Controller: ...
