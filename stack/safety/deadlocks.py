"""Breaking the deadlocks a barrier filter meets (:mod:`stack.safety.barriers`).

A barrier certificate keeps robots apart and never moves one that is not asked to, so
robots can hold each other for good: two meeting head on, a crowd at the centre of a swap,
one robot pressed against an obstacle that its route runs along. :class:`DeadlockBreaker`
watches each robot's progress and, when a robot asked to move makes none for
``deadlock_after_s``, replaces the wishes of it and of the stuck robots joined to it by a
motion the barriers' conditions let through:

- **A crowd turns together** about its centre, counter-clockwise, for
  ``deadlock_circle_s``. A rigid turn keeps every distance within the crowd, so the
  conditions between its robots cannot refuse it, whatever the crowd's shape; two robots
  head on swap sides (each passing the other on its right).
- **A pair that jams again** soon after (``half_turn_after`` deadlocks running, each within
  ``deadlock_memory_s`` of the last) turns half round instead, each robot to where the other
  was, where the map leaves room for the turn. A quarter turn leaves such a pair where the
  controllers drive it straight back into the jam, as where one robot stands on the other's
  goal and the other wants to go past it. Larger crowds keep to the quarter: a half turn of a
  crowd, or one against the table's edge, can leave a robot outside the ring of robots home.
- **A robot held alone, by an obstacle,** slides along it: it turns about the obstacle's
  nearest point, which keeps its distance to the obstacle, the way round that its controller
  asks, edging away from it a little. A turn about the robot's own point would fling it
  outwards ever faster.
- **Robots at their goals beside a stuck one step aside** ``give_way_m`` first: a robot that
  stopped within its goal's tolerance, on the side of a neighbour's goal, can keep that
  neighbour out for good, since nothing pushes a robot that is not asked to move. If the
  crowd is stuck still, it turns next time.

Progress, not speed, says when: robots that jostle to and fro in each other's way move and
get nowhere, and a robot pushed back against its wish gets nowhere either. Robots choose
their commands one after another (:mod:`stack.safety.barrier_kernel`), and of two exactly
head on the one that chooses second keeps their condition by backing off: the first drives
on and pushes it ahead, both moving, for as long as the first has road. Every deadlock
broken is counted (:attr:`DeadlockBreaker.deadlocks`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from stack.safety.barrier_settings import BarrierSettings

SLIDE_OUTWARD = 0.25
"""A robot sliding along an obstacle moves away from it at this share of its sliding speed."""

ClearanceReader = Callable[[np.ndarray], "tuple[float, float, float] | None"]
"""The map's clearance at a point and its gradient, as the obstacles' barrier reads them;
None before the map."""


def steered_points(poses: np.ndarray, offset_m: float) -> np.ndarray:
    """(N, 2) steered points, ``offset_m`` ahead of each axle [m]."""
    return poses[:, :2] + offset_m * np.column_stack([np.cos(poses[:, 2]), np.sin(poses[:, 2])])


def commands_for(poses: np.ndarray, q: np.ndarray, offset_m: float) -> tuple[np.ndarray, np.ndarray]:
    """(v, w) that move the steered points at (N, 2) velocities ``q``: u = J^-1 q, v along
    the heading, w the rest over the offset."""
    c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
    return c * q[:, 0] + s * q[:, 1], (-s * q[:, 0] + c * q[:, 1]) / offset_m


class DeadlockBreaker:
    """The deadlock state of a fleet of ``n`` robots under one barrier filter.

    ``distance_m``: how far apart two steered points are kept; ``radius_m``: a robot's
    circle with half the gap; ``clearance``: reads the map (:data:`ClearanceReader`).
    """

    def __init__(
        self,
        n: int,
        settings: BarrierSettings,
        *,
        distance_m: float,
        radius_m: float,
        clearance: ClearanceReader,
    ) -> None:
        self.settings = settings
        self.distance = distance_m
        self.radius = radius_m
        self._clearance = clearance
        self.anchor = np.zeros((n, 2))
        """Where each robot's steered point was when it last made progress [m]."""
        self.stalled_since = np.full(n, math.nan)
        self.circling_until = np.full(n, -math.inf)
        """Until when each robot turns with its crowd (or slides) [s]."""
        self.centre = np.zeros((n, 2))
        """The point a deadlocked robot turns about [m]."""
        self.omega = np.zeros(n)
        """Its angular speed about it [rad/s]."""
        self.sliding = np.zeros(n, bool)
        """Turning alone, along an obstacle: its centre follows the obstacle's nearest point."""
        self.giving_until = np.full(n, -math.inf)
        self.give_way = np.zeros((n, 2))
        """The velocity of the steered point of a robot stepping aside [m/s]."""
        self.helped = np.zeros(n, bool)
        """A stuck robot whose neighbours at their goals stepped aside for it last time: if
        it is stuck again, it turns."""
        self.strikes = np.zeros(n, np.int64)
        """Deadlocks running (each within ``deadlock_memory_s`` of the last) of each robot
        with its ``partner``."""
        self.partner = np.full(n, -1, np.int64)
        """The other robot of each robot's last deadlock, if that was a pair (else -1)."""
        self.struck_s = np.full(n, -math.inf)
        self.deadlocks = 0
        """Deadlocks broken (a crowd set turning, a robot sliding, robots stepping aside)."""
        self.half_turns = 0
        """Deadlocks broken by a half turn (of :attr:`deadlocks`)."""

    # ----------------------------------------------------------- the wishes
    def turning(
        self, poses: np.ndarray, v: np.ndarray, w: np.ndarray, moving: np.ndarray, t_s: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """The wishes, those of a deadlocked crowd replaced by its rigid turn about its centre
        (or a robot's slide along its obstacle). Only robots asked to move turn: one held or
        stopped meanwhile stands."""
        circling = (t_s < self.circling_until) & moving
        if not circling.any():
            return v, w
        s = self.settings
        points = steered_points(poses, s.offset_m)
        for k in np.flatnonzero(circling & self.sliding):
            nearest = self._nearest_obstacle_point(points[k])
            if nearest is not None:  # turning about the nearest point, tick by tick: along the edge
                self.centre[k] = nearest
                reach = max(float(np.hypot(*(points[k] - nearest))), 1e-3)
                self.omega[k] = math.copysign(s.deadlock_speed_m_s / reach, self.omega[k])
        arm = points - self.centre
        q = self.omega[:, None] * np.column_stack([-arm[:, 1], arm[:, 0]])
        # one sliding along an obstacle edges away from it too: a robot the map's cells let a
        # hair inside the obstacle's barrier may not go along the edge, only away
        out = circling & self.sliding
        q[out] += (
            SLIDE_OUTWARD * s.deadlock_speed_m_s * arm[out] / np.maximum(np.hypot(*arm[out].T), 1e-9)[:, None]
        )
        v_circle, w_circle = commands_for(poses, q, s.offset_m)
        return np.where(circling, v_circle, v), np.where(circling, w_circle, w)

    def stepping_aside(
        self, poses: np.ndarray, v: np.ndarray, w: np.ndarray, aside: np.ndarray, t_s: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """The wishes, those of robots stepping aside (of ``aside``: those standing at their
        goals by choice) replaced by their step's: the filter bends it like any other wish."""
        aside = (t_s < self.giving_until) & aside
        if not aside.any():
            return v, w
        v_aside, w_aside = commands_for(poses, self.give_way, self.settings.offset_m)
        return np.where(aside, v_aside, v), np.where(aside, w_aside, w)

    # ------------------------------------------------------------ watching
    def watch(
        self,
        poses: np.ndarray,
        wished: np.ndarray,
        given: np.ndarray,
        moving: np.ndarray,
        at_goal: np.ndarray,
        t_s: float,
    ) -> None:
        """``wished``, ``given``: (N, 2) velocities of the steered points, asked and let through
        [m/s]; ``at_goal``: robots standing at their goals by choice, who may step aside. A
        robot asked to move whose steered point stays within ``deadlock_progress_m`` of where
        it was, or has gone back from there against its wish, is stalled; once one has been
        for ``deadlock_after_s``, it and every robot joined to it through neighbours within
        ``reach_m`` that is stuck too (stalled for a second, or let through less than a fifth
        of what it asks) make a crowd, and the crowd is freed as the module says."""
        s = self.settings
        points = steered_points(poses, s.offset_m)
        circling = t_s < self.circling_until
        asking = moving & ~circling & (np.hypot(*wished.T) > 1e-3)
        moved = points - self.anchor
        progressed = (np.hypot(*moved.T) > s.deadlock_progress_m) & ((moved * wished).sum(axis=1) >= 0)
        self.helped[progressed] = False
        fresh = ~asking | progressed | np.isnan(self.stalled_since)
        self.anchor[fresh] = points[fresh]
        self.stalled_since[fresh] = t_s
        self.stalled_since[~asking] = math.nan
        stalled_s = np.where(asking, t_s - self.stalled_since, 0.0)
        due = asking & (stalled_s >= s.deadlock_after_s)
        if not due.any():
            return
        stuck = asking & ((stalled_s >= 1.0) | (np.hypot(*given.T) < 0.2 * np.hypot(*wished.T)))
        near = np.hypot(*(points[:, None, :] - points[None, :, :]).transpose(2, 0, 1)) <= s.reach_m
        crowd = due.copy()
        while True:  # grow the crowd through stuck neighbours
            grown = crowd | (stuck & near[crowd].any(axis=0))
            if (grown == crowd).all():
                break
            crowd = grown
        if self._step_aside(points, crowd, at_goal & ~crowd, t_s):
            return
        strikes = self._strike(crowd, t_s)
        around = crowd | near[crowd].any(axis=0)
        if around.sum() < 2:
            self._slide(points, wished, np.flatnonzero(crowd), t_s)
            return
        self._turn(points, crowd, around, strikes, t_s)

    def _turn(
        self, points: np.ndarray, crowd: np.ndarray, around: np.ndarray, strikes: int, t_s: float
    ) -> None:
        """Set ``crowd`` turning about the centre of it and of whoever stands round it
        (``around``): a lone robot turns about the middle of it and those in its way, never
        faster than about a pair's middle; a quarter turn, or half round for a pair that
        jams again where there is room."""
        s = self.settings
        centre = points[around].mean(axis=0)
        arm = np.hypot(*(points[crowd] - centre).T)
        self.centre[crowd] = centre
        omega = s.deadlock_speed_m_s / max(float(arm.max()), self.distance / 2)
        circle_s = s.deadlock_circle_s
        if (
            0 < s.half_turn_after <= strikes
            and math.pi / omega > circle_s
            and self._room_to_turn(centre, float(arm.max()))
        ):
            circle_s = math.pi / omega
            self.half_turns += 1
        self.omega[crowd] = omega
        self.sliding[crowd] = False
        self.circling_until[crowd] = t_s + circle_s
        self.stalled_since[crowd] = math.nan
        self.deadlocks += 1

    def _step_aside(self, points: np.ndarray, crowd: np.ndarray, at_goal: np.ndarray, t_s: float) -> bool:
        """Robots at their goals within reach of the stuck ``crowd``'s distance step
        ``give_way_m`` away from the nearest of it; whether any does."""
        s = self.settings
        if s.give_way_m <= 0 or self.helped[crowd].any():
            self.helped[crowd] = False
            return False
        gaps = np.hypot(*(points[:, None, :] - points[None, crowd, :]).transpose(2, 0, 1))
        beside = at_goal & (gaps.min(axis=1) <= self.distance + s.give_way_m)
        if not beside.any():
            return False
        for k in np.flatnonzero(beside):
            away = points[k] - points[crowd][int(np.argmin(gaps[k]))]
            self.give_way[k] = s.deadlock_speed_m_s * away / max(float(np.hypot(*away)), 1e-9)
            self.giving_until[k] = t_s + s.give_way_m / s.deadlock_speed_m_s
        self.helped[crowd] = True
        self.stalled_since[crowd] = math.nan
        self.deadlocks += 1
        return True

    def _strike(self, crowd: np.ndarray, t_s: float) -> int:
        """Count the deadlock of ``crowd``: how many times running these same two robots have
        deadlocked together; 0 for a crowd that is not a pair."""
        members = np.flatnonzero(crowd)
        if len(members) != 2:
            self.partner[members] = -1
            return 0
        a, b = int(members[0]), int(members[1])
        again = (
            self.partner[a] == b
            and self.partner[b] == a
            and t_s - self.struck_s[a] <= self.settings.deadlock_memory_s
        )
        self.strikes[members] = self.strikes[a] + 1 if again else 1
        self.partner[a], self.partner[b] = b, a
        self.struck_s[members] = t_s
        return int(self.strikes[a])

    def _slide(self, points: np.ndarray, wished: np.ndarray, alone: np.ndarray, t_s: float) -> None:
        """Robots held alone, by an obstacle, turn about the obstacle's nearest point, tick by
        tick, the way round their controllers ask, for ``deadlock_circle_s``."""
        s = self.settings
        for k in alone:
            nearest = self._nearest_obstacle_point(points[k])
            self.stalled_since[k] = math.nan
            if nearest is None:
                continue
            arm = points[k] - nearest
            turning_left = float(-arm[1] * wished[k, 0] + arm[0] * wished[k, 1]) >= 0.0
            self.centre[k] = nearest
            speed = s.deadlock_speed_m_s / max(float(np.hypot(*arm)), 1e-3)
            self.omega[k] = speed if turning_left else -speed
            self.sliding[k] = True
            self.circling_until[k] = t_s + s.deadlock_circle_s
            self.deadlocks += 1

    def _room_to_turn(self, centre: np.ndarray, arm: float) -> bool:
        """Whether a crowd turning about ``centre`` with robots out to ``arm`` stays clear of
        the obstacles and the table's edge (the map's clearance there)."""
        read = self._clearance(centre)
        return read is None or read[0] >= arm + self.radius

    def _nearest_obstacle_point(self, point: np.ndarray) -> np.ndarray | None:
        """The nearest point of an obstacle or the table's edge, down the clearance's slope;
        None before the map or where the slope is flat."""
        read = self._clearance(point)
        if read is None:
            return None
        value, gx, gy = read
        slope = float(np.hypot(gx, gy))
        if slope < 0.5:
            return None
        return point - value * np.array([gx, gy]) / slope
