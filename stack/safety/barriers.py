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
- a robot that makes no progress (its steered point stays within
  ``deadlock_progress_m``) though its controller asks to move, for
  ``deadlock_after_s``, is deadlocked: it and the stuck robots joined to it turn
  together about their centre, counter-clockwise, for ``deadlock_circle_s`` (a
  rigid turn keeps every distance in the crowd, so the conditions let it), and the
  event is counted; a robot held alone, by an obstacle, slides along it instead, turning
  about the obstacle's nearest point the way its controller asks. Where robots at their
  goals stand beside the stuck ones, they first step ``give_way_m`` aside (a robot
  that stopped within its goal's tolerance of its goal, on the side of a neighbour's,
  can keep that neighbour out for good: nothing pushes it); if the crowd is stuck
  still, it circles next time. A pair stuck again soon after (``half_turn_after``
  deadlocks running: a quarter turn brought it back to where it jams, as where one
  robot stands on the other's goal and the other wants to go past it) turns half round
  instead, each robot to where the other was, where the map leaves room for the turn;
- a step on which a robot is cornered falls back to every robot keeping half of
  each condition (:mod:`stack.safety.barrier_kernel`), and is counted; a robot
  already too close is held to "come no closer", also counted.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Annotated

import numpy as np
from pydantic import Field

from stack.config.schema import PluginSettings
from stack.kinematics import within_wheels
from stack.safety.base import SafetyFilter
from stack.safety.holds import HoldReason

if TYPE_CHECKING:
    from stack.config.schema import ArenaConfig
    from stack.occupancy import OccupancyMap


SLIDE_OUTWARD = 0.25
"""A robot sliding along an obstacle moves away from it at this share of its sliding speed."""


class BarrierSettings(PluginSettings):
    offset_m: Annotated[float, Field(gt=0, le=0.1)] = 0.01
    """The point steered, this far ahead of the axle [m]: shorter keeps the robots' distance
    tighter, longer turns them more eagerly."""
    gap_m: Annotated[float, Field(ge=0, le=0.5)] = 0.006
    """Space kept between two robots' circumscribed circles, and between a robot's and an
    obstacle [m]."""
    gamma: Annotated[float, Field(gt=0, le=1000)] = 4.0
    """How fast a barrier may be approached: its value may fall at most gamma times itself per
    second [1/s]."""
    reach_m: Annotated[float, Field(gt=0, le=5)] = 0.3
    """Robots and obstacles farther than this are not looked at [m]."""
    delay_s: Annotated[float, Field(ge=0, le=2)] | None = None
    """From a pose's exposure to the wheels' response [s]; unset: the config's timing (the
    pose's latency, the radio's, a camera frame) and the motors' time constant."""
    route_clearance_m: Annotated[float, Field(ge=0, le=0.05)] = 0.006
    """Clearance the routes keep from the obstacles beyond the guard band, under this filter
    [m]: a route along the guard band's edge runs inside the obstacles' barrier (the gap's
    half, the margin for the delay), which holds a robot there for good. Half the gap, a
    cell of the map and the delay's margin at route speeds."""
    deadlock_after_s: Annotated[float, Field(gt=0)] = 3.0
    """No progress for this long, though the controller asks to move: a deadlock [s]."""
    deadlock_progress_m: Annotated[float, Field(gt=0, le=0.5)] = 0.01
    """Progress is the steered point getting this far from where it was [m]: two robots that
    jostle to and fro in each other's way make none."""
    deadlock_circle_s: Annotated[float, Field(gt=0)] = 4.0
    """How long a deadlocked crowd circles before its controllers drive again [s]."""
    deadlock_speed_m_s: Annotated[float, Field(gt=0, le=1)] = 0.02
    """How fast the outermost robot of a circling crowd goes [m/s]: slowly, since a crowd
    circling fast in a jam leaves the conditions' first-order view of it behind."""
    give_way_m: Annotated[float, Field(ge=0, le=0.1)] = 0.01
    """How far a robot standing at its goal steps aside, at ``deadlock_speed_m_s``, for a
    stuck robot beside it, away from it [m]: about a goal's tolerance, so that it stays at
    its goal (0: never; the crowd circles at once)."""
    half_turn_after: Annotated[int, Field(ge=0)] = 2
    """A pair of robots deadlocked together for the this-many-th time running (each within
    ``deadlock_memory_s`` of the last) turns half round (0: never):
    each to where the other was, where two robots meeting head on want to go, if the map
    leaves room for the turn. A pair turned a quarter (``deadlock_circle_s``) drove back
    into its jam, again and again for minutes, where one robot stood on the other's goal
    and the other wanted to go past it: two of 500 soak episodes of the swap ran out of
    time so. Larger crowds keep to the quarter: their half turns, and turns against the
    table's edge, left robots pinned outside the ring of robots home."""
    deadlock_memory_s: Annotated[float, Field(gt=0)] = 20.0
    """Deadlocks of a robot this close after each other count as running [s]."""
    bent_speed_m_s: Annotated[float, Field(gt=0, le=1)] = 0.06
    """A bent command moves a robot's steered point no faster than the controller's wish, or
    than this where the wish is slower [m/s]. The nearest safe command can lie far out on an
    edge of the safe set: a robot asked to creep, pushed back and forth by a crowd, was sent
    at 0.18 m/s, and its motors' lag then carried it past its margin for the delay."""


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
        self._anchor = np.zeros((n, 2))
        """Where each robot's steered point was when it last made progress [m]."""
        self._stalled_since = np.full(n, math.nan)
        self._circling_until = np.full(n, -math.inf)
        self._centre = np.zeros((n, 2))
        """The point a deadlocked robot circles about [m]."""
        self._omega = np.zeros(n)
        """Its angular speed about it [rad/s]."""
        self._sliding = np.zeros(n, bool)
        """Circling alone, along an obstacle: its centre follows the obstacle's nearest point."""
        self._giving_until = np.full(n, -math.inf)
        self._give_way = np.zeros((n, 2))
        """The velocity of the steered point of a robot stepping aside [m/s]."""
        self._helped = np.zeros(n, bool)
        """A stuck robot whose neighbours at their goals stepped aside for it last time: if
        it is stuck again, it circles."""
        self._strikes = np.zeros(n, np.int64)
        """Deadlocks running (each within ``deadlock_memory_s`` of the last) of each robot
        with its ``_partner``."""
        self._partner = np.full(n, -1, np.int64)
        """The other robot of each robot's last deadlock, if that was a pair (else -1)."""
        self._struck_s = np.full(n, -math.inf)
        self.half_turns = 0
        """Deadlocks broken by a half turn (of ``deadlocks``)."""
        self.relaxed_steps = 0
        """Robot-steps whose conditions could not all hold and were relaxed."""
        self.deadlocks = 0
        """Deadlocks broken (a crowd set circling)."""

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
            "deadlocks_broken": self.deadlocks,
            "deadlocks_by_half_turns": self.half_turns,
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
        vt, wt = self._circling(poses, *self._within_wheels(v, w), moving, t_s)
        vt, wt = self._stepping_aside(poses, vt, wt, t_s)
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
        self._watch_for_deadlocks(poses, self._steered(poses, v, w), self._q, moving, t_s)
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

    def _commands_for(self, poses: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(v, w) that move the steered points at (N, 2) velocities ``q``: u = J^-1 q, v along
        the heading, w the rest over the offset (the inverse of :meth:`_steered`)."""
        c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
        return c * q[:, 0] + s * q[:, 1], (-s * q[:, 0] + c * q[:, 1]) / self.settings.offset_m

    def _steered(self, poses: np.ndarray, v: np.ndarray, w: np.ndarray) -> np.ndarray:
        """(N, 2) velocities of the steered points for commands (v, w): q = J(phi) (v, w)."""
        c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
        ahead = self.settings.offset_m
        return np.column_stack([c * v - ahead * s * w, s * v + ahead * c * w])

    def _circling(
        self, poses: np.ndarray, v: np.ndarray, w: np.ndarray, moving: np.ndarray, t_s: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """The wishes, those of a deadlocked crowd replaced by one rigid turn of the crowd about
        its centre, counter-clockwise. A rigid turn keeps every distance within the crowd as it
        is, so the conditions between its robots let it through whatever the crowd's shape;
        two robots meeting head on swap places (each passing the other on its right), and a
        ring of robots sent across it carries every one of them towards the opposite side.
        Only robots asked to move circle: one held or stopped meanwhile stands."""
        circling = (t_s < self._circling_until) & moving
        if not circling.any():
            return v, w
        points = self._points(poses)
        for k in np.flatnonzero(circling & self._sliding):
            nearest = self._nearest_obstacle_point(points[k])
            if nearest is not None:  # turning about the nearest point, tick by tick: along the edge
                self._centre[k] = nearest
                reach = max(float(np.hypot(*(points[k] - nearest))), 1e-3)
                self._omega[k] = math.copysign(self.settings.deadlock_speed_m_s / reach, self._omega[k])
        arm = points - self._centre
        q = self._omega[:, None] * np.column_stack([-arm[:, 1], arm[:, 0]])
        # one sliding along an obstacle edges away from it too: a robot the map's cells let a
        # hair inside the obstacle's barrier may not go along the edge, only away
        out = circling & self._sliding
        q[out] += (
            SLIDE_OUTWARD
            * self.settings.deadlock_speed_m_s
            * arm[out]
            / np.maximum(np.hypot(*arm[out].T), 1e-9)[:, None]
        )
        v_circle, w_circle = self._commands_for(poses, q)
        return np.where(circling, v_circle, v), np.where(circling, w_circle, w)

    def _stepping_aside(
        self, poses: np.ndarray, v: np.ndarray, w: np.ndarray, t_s: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """The wishes, those of robots stepping aside (standing at their goals, beside a stuck
        robot) replaced by their step's: the filter bends it like any other wish."""
        aside = (t_s < self._giving_until) & self.yielding & self.home
        if not aside.any():
            return v, w
        v_aside, w_aside = self._commands_for(poses, self._give_way)
        return np.where(aside, v_aside, v), np.where(aside, w_aside, w)

    def _step_aside(self, points: np.ndarray, crowd: np.ndarray, t_s: float) -> bool:
        """Robots at their goals within reach of the stuck ``crowd``'s distance step
        ``give_way_m`` away from the nearest of it; whether any does."""
        s = self.settings
        if s.give_way_m <= 0 or self._helped[crowd].any():
            self._helped[crowd] = False
            return False
        gaps = np.hypot(*(points[:, None, :] - points[None, crowd, :]).transpose(2, 0, 1))
        beside = self.home & self.yielding & ~crowd & (gaps.min(axis=1) <= self.distance + s.give_way_m)
        if not beside.any():
            return False
        for k in np.flatnonzero(beside):
            away = points[k] - points[crowd][int(np.argmin(gaps[k]))]
            self._give_way[k] = s.deadlock_speed_m_s * away / max(float(np.hypot(*away)), 1e-9)
            self._giving_until[k] = t_s + s.give_way_m / s.deadlock_speed_m_s
        self._helped[crowd] = True
        self._stalled_since[crowd] = math.nan
        self.deadlocks += 1
        return True

    def _strike(self, crowd: np.ndarray, t_s: float) -> int:
        """Count the deadlock of ``crowd``: how many times running (each within
        ``deadlock_memory_s`` of the last) these same two robots have deadlocked together; 0
        for a crowd that is not a pair."""
        members = np.flatnonzero(crowd)
        if len(members) != 2:
            self._partner[members] = -1
            return 0
        a, b = int(members[0]), int(members[1])
        again = (
            self._partner[a] == b
            and self._partner[b] == a
            and t_s - self._struck_s[a] <= self.settings.deadlock_memory_s
        )
        self._strikes[members] = self._strikes[a] + 1 if again else 1
        self._partner[a], self._partner[b] = b, a
        self._struck_s[members] = t_s
        return int(self._strikes[a])

    def _slide(self, points: np.ndarray, wished: np.ndarray, alone: np.ndarray, t_s: float) -> None:
        """Robots held alone, by an obstacle, turn about the obstacle's nearest point, tick by
        tick (as a crowd turns about its centre: their distance to it stays as it is, so its
        barrier lets them), the way round that goes the way their controllers ask: they
        slide along the obstacle and round its corner for ``deadlock_circle_s``. A turn about
        a robot's own point would fling it outwards ever faster."""
        s = self.settings
        for k in alone:
            nearest = self._nearest_obstacle_point(points[k])
            self._stalled_since[k] = math.nan
            if nearest is None:
                continue
            arm = points[k] - nearest
            turning_left = float(-arm[1] * wished[k, 0] + arm[0] * wished[k, 1]) >= 0.0
            self._centre[k] = nearest
            speed = s.deadlock_speed_m_s / max(float(np.hypot(*arm)), 1e-3)
            self._omega[k] = speed if turning_left else -speed
            self._sliding[k] = True
            self._circling_until[k] = t_s + s.deadlock_circle_s
            self.deadlocks += 1

    def _clearance_at(self, point: np.ndarray) -> tuple[float, float, float] | None:
        """The map's clearance at ``point`` and its gradient, as the obstacles' barrier reads
        them; None before the map."""
        from stack.safety.barrier_kernel import clearance_and_gradient

        if min(self._clearance.shape) < 2:
            return None
        return clearance_and_gradient(self._clearance, self._resolution, float(point[0]), float(point[1]))

    def _room_to_turn(self, centre: np.ndarray, arm: float) -> bool:
        """Whether a crowd turning about ``centre`` with robots out to ``arm`` stays clear of
        the obstacles and the table's edge (the map's clearance there)."""
        read = self._clearance_at(centre)
        return read is None or read[0] >= arm + self.radius

    def _nearest_obstacle_point(self, point: np.ndarray) -> np.ndarray | None:
        """The nearest point of an obstacle or the table's edge, down the clearance's slope as
        the obstacles' barrier reads it; None before the map or where the slope is flat."""
        read = self._clearance_at(point)
        if read is None:
            return None
        value, gx, gy = read
        slope = float(np.hypot(gx, gy))
        if slope < 0.5:
            return None
        return point - value * np.array([gx, gy]) / slope

    def _points(self, poses: np.ndarray) -> np.ndarray:
        """(N, 2) steered points [m]."""
        ahead = self.settings.offset_m
        return poses[:, :2] + ahead * np.column_stack([np.cos(poses[:, 2]), np.sin(poses[:, 2])])

    def _watch_for_deadlocks(
        self, poses: np.ndarray, wished: np.ndarray, given: np.ndarray, moving: np.ndarray, t_s: float
    ) -> None:
        """``wished``, ``given``: (N, 2) velocities of the steered points, asked and let through
        [m/s]. A robot asked to move whose steered point stays within ``deadlock_progress_m``
        of where it was is stalled; once one has been for ``deadlock_after_s``, it and every
        robot joined to it through neighbours within ``reach_m`` that is stuck too (stalled
        for a second, or let through less than a fifth of what it asks) circle together.
        Progress, not speed, says when: robots that jostle to and fro in each other's way
        move, and get nowhere."""
        points = self._points(poses)
        circling = t_s < self._circling_until
        asking = moving & ~circling & (np.hypot(*wished.T) > 1e-3)
        progressed = np.hypot(*(points - self._anchor).T) > self.settings.deadlock_progress_m
        self._helped[progressed] = False
        fresh = ~asking | progressed | np.isnan(self._stalled_since)
        self._anchor[fresh] = points[fresh]
        self._stalled_since[fresh] = t_s
        self._stalled_since[~asking] = math.nan
        stalled_s = np.where(asking, t_s - self._stalled_since, 0.0)
        due = asking & (stalled_s >= self.settings.deadlock_after_s)
        if not due.any():
            return
        stuck = asking & ((stalled_s >= 1.0) | (np.hypot(*given.T) < 0.2 * np.hypot(*wished.T)))
        near = (
            np.hypot(*(points[:, None, :] - points[None, :, :]).transpose(2, 0, 1)) <= self.settings.reach_m
        )
        crowd = due.copy()
        while True:  # grow the crowd through stuck neighbours
            grown = crowd | (stuck & near[crowd].any(axis=0))
            if (grown == crowd).all():
                break
            crowd = grown
        if self._step_aside(points, crowd, t_s):
            return
        strikes = self._strike(crowd, t_s)
        around = crowd | near[crowd].any(axis=0)
        if around.sum() < 2:
            self._slide(points, wished, np.flatnonzero(crowd), t_s)
            return
        # the centre of the crowd and of whoever stands round it: a lone robot turns about the
        # middle of it and those in its way, never faster than about a pair's middle
        centre = points[around].mean(axis=0)
        arm = np.hypot(*(points[crowd] - centre).T)
        self._centre[crowd] = centre
        s = self.settings
        omega = s.deadlock_speed_m_s / max(float(arm.max()), self.distance / 2)
        circle_s = s.deadlock_circle_s
        # only a pair that jams again and again swaps so: a lone robot turning about those in
        # its way (who stand) would be carried half round them, away from where it was going;
        # larger crowds' half turns, and a pair's met once, left robots pinned outside the
        # ring of those home
        if (
            0 < s.half_turn_after <= strikes
            and math.pi / omega > circle_s
            and self._room_to_turn(centre, float(arm.max()))
        ):
            circle_s = math.pi / omega
            self.half_turns += 1
        self._omega[crowd] = omega
        self._sliding[crowd] = False
        self._circling_until[crowd] = t_s + circle_s
        self._stalled_since[crowd] = math.nan
        self.deadlocks += 1
