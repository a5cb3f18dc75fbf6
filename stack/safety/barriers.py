"""``safety.filter = "barriers"``: barrier certificates that bend each robot's (v, w) as little
as keeps the fleet apart, off the obstacles and within the wheels' limits.

The circle rules stop and release robots, and a crowd of them can hold each other
for good. A barrier certificate instead changes every command minimally and
continuously (:mod:`stack.safety.barrier_kernel`: one exact two-variable problem
per robot over its neighbours), so any controller, or a learned policy, can be
made safe without knowing the rules. What it adds around the kernel:

- the distance between robots grows with how far each may have gone unseen: its
  steered point's last speed times the delay from exposure to the wheels' response
  (``delay_s``, from the config's timing and the motors' time constant unless set),
  and for a robot whose pose is stale, its speed when last seen times the time since
  as well, up to its firmware watchdog (its stop may not have reached it);
- robots that are not driving stand, and the others keep clear of them; but one
  that stands by choice (at its goal: ``yielding``) makes way when another comes
  (its wish to stand is bent like any other), so a robot home beside another's goal
  does not keep it out; one stopped for its own state (stale pose, radio) or by the
  operator never moves;
- routes keep ``route_clearance_m`` more from the obstacles than the guard band (the
  obstacles' barrier would hold a robot on a route along the band's edge), and a
  robot the filter pushed off its route is re-routed when its way to its target
  crosses the band (``displaces``: :class:`~stack.runtime.replanner.Replanner`);
- a robot that makes no progress though its controller asks to move is deadlocked,
  and it and the stuck robots joined to it are freed by a motion the conditions let
  through (:mod:`stack.safety.deadlocks`: a crowd turns together, a pair that jams
  again turns half round, a robot held by an obstacle slides along it, robots at their
  goals step aside), and the event is counted;
- a step on which a robot is cornered falls back to every robot keeping half of
  each condition (:mod:`stack.safety.barrier_kernel`), and is counted; a robot
  already too close is held to "come no closer", also counted.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from stack.kinematics import within_wheels
from stack.safety.barrier_settings import BarrierSettings
from stack.safety.base import SafetyFilter
from stack.safety.deadlocks import DeadlockBreaker
from stack.safety.holds import HoldReason

if TYPE_CHECKING:
    from stack.config.schema import ArenaConfig
    from stack.occupancy import OccupancyMap


class BarrierFilter(SafetyFilter):
    name = "barriers"
    displaces = True
    on_predicted_poses = True
    settings_model = BarrierSettings

    def __init__(
        self,
        robot_ids: list[int],
        settings: BarrierSettings,
        *,
        body_radius_m: float,
        half_base_m: float,
        wheel_speed_m_s: float,
        delay_s: float,
        blind_s: float = 0.0,
    ) -> None:
        super().__init__(robot_ids)
        self.settings = settings
        self.radius = body_radius_m + settings.gap_m / 2
        # offset points this far apart keep the robots' circles (centres `offset` behind) apart
        self.distance = 2 * self.radius + 2 * settings.offset_m
        self.half_base = half_base_m
        self.wheel_speed = wheel_speed_m_s
        self.delay_s = delay_s
        self.route_clearance_m = settings.route_clearance_m
        self.blind_s = blind_s
        """How long a robot no longer seen may still drive on its last command, at most: until
        its firmware's watchdog stops it and its motors spin down [s]."""
        self._clearance = np.zeros((1, 1), np.float32)
        self._resolution = 1.0
        n = len(robot_ids)
        self._v = np.zeros(n)
        self._w = np.zeros(n)
        self._relaxed = np.zeros(n, bool)
        self._q = np.zeros((n, 2))
        """Each robot's steered point's velocity last step [m/s]."""
        self._speed_seen = np.zeros(n)
        """Each robot's steered point's speed on the last step its pose was fresh [m/s]."""
        self._unseen_since = np.full(n, math.nan)
        self.fallbacks = 0
        """Steps on which a robot was cornered and every robot kept half of each condition."""
        self.deadlock = DeadlockBreaker(
            n, settings, distance_m=self.distance, radius_m=self.radius, clearance=self._clearance_at
        )
        """Deadlocks and how they are broken (:mod:`stack.safety.deadlocks`)."""
        self.relaxed_steps = 0
        """Robot-steps whose conditions could not all hold and were relaxed."""

    @classmethod
    def from_config(cls, config: ArenaConfig, robot_ids: list[int]) -> BarrierFilter:
        settings = config.safety.settings(BarrierSettings, cls.name)
        robot = config.robot
        timing = config.timing
        delay = settings.delay_s
        if delay is None:
            delay = (
                timing.pose_latency_s
                + config.radio.latency_s
                + 1.0 / config.camera.fps
                + robot.motor_time_constant_s
            )
        return cls(
            robot_ids,
            settings,
            body_radius_m=robot.body_size_m * math.sqrt(0.5),
            half_base_m=robot.wheel_base_m / 2,
            wheel_speed_m_s=robot.max_wheel_rpm * 2 * math.pi / 60 * robot.wheel_radius_m,
            delay_s=delay,
            blind_s=robot.firmware_watchdog_s + robot.motor_time_constant_s,
        )

    def counts(self) -> dict[str, float]:
        return {
            **super().counts(),
            "deadlocks_broken": self.deadlock.deadlocks,
            "deadlocks_by_half_turns": self.deadlock.half_turns,
            "cornered_steps": self.fallbacks,
            "relaxed_robot_steps": self.relaxed_steps,
        }

    def use_map(self, occupancy: OccupancyMap) -> None:
        self._clearance = np.ascontiguousarray(occupancy.clearance_m, dtype=np.float32)
        self._resolution = occupancy.resolution_m

    def rules(
        self, poses: np.ndarray, seen: np.ndarray, active: np.ndarray, t_s: float
    ) -> dict[int, tuple[HoldReason, set[int]]]:
        return {}

    def bend(
        self, poses: np.ndarray, v: np.ndarray, w: np.ndarray, t_s: float
    ) -> tuple[np.ndarray, np.ndarray]:
        from stack.safety.barrier_kernel import barrier_commands

        # every robot asked to move is filtered (on a route, or driven by the operator), and
        # so is every one that may make way (at its goal): its wish to stand is bent too
        moving = ~self.stop & (np.abs(v) + np.abs(w) > 0)
        margin = self._margins(t_s)
        s = self.settings
        at_goal = self.yielding & self.home
        vt, wt = self.deadlock.turning(poses, *self._within_wheels(v, w), moving, t_s)
        vt, wt = self.deadlock.stepping_aside(poses, vt, wt, at_goal, t_s)
        arguments = (
            np.ascontiguousarray(poses, dtype=np.float64),
            np.ascontiguousarray(vt, dtype=np.float64),
            np.ascontiguousarray(wt, dtype=np.float64),
            moving | self.yielding,
            s.offset_m,
            self.distance,
            margin,
            s.reach_m,
            s.gamma,
            self.wheel_speed,
            self.half_base,
            self._clearance,
            self._resolution,
            self.radius,
            s.bent_speed_m_s,
        )
        barrier_commands(*arguments, self._q, True, self._v, self._w, self._relaxed)
        if self._relaxed.any():
            # someone is cornered: this step every robot keeps its half of each condition
            self.fallbacks += 1
            barrier_commands(*arguments, self._q, False, self._v, self._w, self._relaxed)
        self._q[:] = self._steered(poses, self._v, self._w)
        self.relaxed_steps += int(self._relaxed.sum())
        self.deadlock.watch(poses, self._steered(poses, v, w), self._q, moving, at_goal, t_s)
        return self._v.copy(), self._w.copy()

    def _margins(self, t_s: float) -> np.ndarray:
        """How far each steered point may have gone unseen [m]: its last speed over the delay,
        and for a robot whose pose is stale, its speed when last seen over the delay and the
        time since, up to ``blind_s`` (its stop may not have reached it: a lost radio frame,
        a robot that went out of sight still driving)."""
        speed = np.hypot(*self._q.T)
        seen = self.seen
        self._speed_seen[seen] = speed[seen]
        self._unseen_since[seen] = math.nan
        self._unseen_since[~seen & np.isnan(self._unseen_since)] = t_s
        blind = np.minimum(t_s - self._unseen_since, self.blind_s)  # NaN where seen: not used
        return np.where(seen, speed * self.delay_s, self._speed_seen * (self.delay_s + blind))

    def _within_wheels(self, v: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The wishes scaled down, where the wheels could not follow them, to the fastest the
        wheels can, keeping each robot's curvature. The nearest safe command to a wish far past
        the limits would lie on their corner, at full speed in some other direction."""
        v, w, _ = within_wheels(v, w, self.wheel_speed, self.half_base)
        return v, w

    def _steered(self, poses: np.ndarray, v: np.ndarray, w: np.ndarray) -> np.ndarray:
        """(N, 2) velocities of the steered points for commands (v, w): q = J(phi) (v, w)."""
        c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
        ahead = self.settings.offset_m
        return np.column_stack([c * v - ahead * s * w, s * v + ahead * c * w])

    def _clearance_at(self, point: np.ndarray) -> tuple[float, float, float] | None:
        """The map's clearance at ``point`` and its gradient, as the obstacles' barrier reads
        them; None before the map."""
        from stack.safety.barrier_kernel import clearance_and_gradient

        if min(self._clearance.shape) < 2:
            return None
        return clearance_and_gradient(self._clearance, self._resolution, float(point[0]), float(point[1]))
