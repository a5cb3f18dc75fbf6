"""The collision monitor: the reference system's circle rules, and what goes past them.

Each robot carries a front and a rear circle. For every pair of robots:

- only the front circles meet (a front or perpendicular approach): the robot
  with the higher id stops, the lower id keeps the right of way;
- a rear circle of one meets the front circle of the other (one following
  the other): the follower, whose front circle is involved, stops;
- one circle of a robot meets both circles of the other (a side approach):
  both stop, and only an operator's override releases them.

Holds release by themselves when the circles are ``release_margin_m`` apart
again (hysteresis), except the side approach.

Past the reference's rules, which only settle crossing paths:

- a robot the camera has lost sight of still blocks the lanes of the others
  (the gap rule below) where it was last seen, grown by as far as it may have
  driven on before its own stop took hold: it is blind, not gone;
- a moving robot never drives on into a robot in its lane ahead nearer than
  ``min_gap_m`` (a head-on meeting, a robot parked on the route): it may only
  turn; this alone keeps bodies from touching;
- a robot held longer than ``replan_after_s`` is reported as due for a new
  route around the robots that hold it; once it has one, their rules stop
  holding it (the gap rule stays), while they stand still (YIELD) until it
  is out of reach of their circles, or its pass is itself held up that long;
  passing alongside them latches no side approach.
  In a group held by each other, the lowest id replans first; without a
  yield, two robots replanning round each other at once meet again on the
  same side, over and over.

Every hold, its cause, who caused it, its duration and how it ended is kept.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Annotated

import numpy as np
from pydantic import Field

from stack.config.schema import PluginSettings, SafetyConfig
from stack.safety.base import SafetyFilter
from stack.safety.holds import Hold, HoldReason

if TYPE_CHECKING:
    from stack.config.schema import ArenaConfig

__all__ = ["CollisionMonitor", "Hold", "HoldReason"]

STOP_LAG_S = 0.35
"""From a robot's pose going stale to its wheels at rest: a control tick, the radio's path
and the motors' spin-down [s]. A blind robot may have driven on this long past the pose
timeout at its last speed."""


class CircleRules(PluginSettings):
    """The circle rules' own settings (the table `[safety.circle_rules]`): each robot's two
    monitor circles, the gap rule and when a held robot replans."""

    circle_radius_m: Annotated[float, Field(gt=0)] = 0.045
    """Radius of each robot's front and rear monitor circles [m]."""
    front_offset_m: float = 0.025
    """Centre of the front circle ahead of the robot's reference point [m]."""
    rear_offset_m: float = 0.025
    """Centre of the rear circle behind it [m]."""
    release_margin_m: Annotated[float, Field(ge=0)] = 0.01
    """Hysteresis: circles must be this far apart before a hold is released [m]."""
    min_gap_m: Annotated[float, Field(gt=0)] = 0.02
    """A robot never drives on towards another robot whose body is closer than this [m]."""
    replan_after_s: Annotated[float, Field(gt=0, le=3600)] = 3.0
    """A robot held longer than this replans around the robots that hold it [s]."""


FRONT_FRONT = HoldReason("front_front", "front-front: the higher id gives way", "#e0202a")
FOLLOWING = HoldReason("following", "following: the follower waits", "#ff8c00")
SIDE = HoldReason("side", "side approach: both wait for the operator", "#c000c0")
YIELD = HoldReason("yield", "another robot is passing round it", "#00a0c0")
TOO_CLOSE = HoldReason("too_close", "another robot is right ahead", "#d8b000", stops=False)


class CollisionMonitor(SafetyFilter):
    name = "circle_rules"
    settings_model = CircleRules
    hold_reasons = (FRONT_FRONT, FOLLOWING, SIDE, TOO_CLOSE, YIELD)

    def __init__(
        self,
        config: SafetyConfig,
        robot_ids: list[int],
        body_radius_m: float,
        circles: CircleRules | None = None,
    ) -> None:
        from stack.safety.circle_kernel import circles_and_lanes

        super().__init__(robot_ids)
        self.config = config
        self.circles = circles or config.settings(CircleRules, self.name)
        self.min_gap_m = self.circles.min_gap_m
        self.drawn_circles = (
            self.circles.circle_radius_m,
            self.circles.front_offset_m,
            self.circles.rear_offset_m,
        )
        self._circles_and_lanes = circles_and_lanes
        n = len(robot_ids)
        self.body_radius_m = body_radius_m
        # engaged[i, j, a, b]: circle a of i meets circle b of j (a, b: 0 front, 1 rear), with hysteresis
        self._engaged = np.zeros((n, n, 2, 2), bool)
        self._side_latched = np.zeros((n, n), bool)
        self._exempt = np.zeros((n, n), bool)
        # yielding[j, i]: j stands still while i, which replanned round it, passes
        self._yielding = np.zeros((n, n), bool)
        self._speed_when_seen = np.zeros(n)
        """Each robot's forward speed [m/s] on the last tick its pose was fresh."""
        self._load_compiled()

    def _load_compiled(self) -> None:
        """Load the compiled geometry now, not on the first tick: with the robots driving, a
        fresh process would otherwise stall its loop for as long as loading takes."""
        poses, flags = np.zeros((2, 3)), np.zeros((2, 2, 2, 2), bool)
        pairs = np.zeros((2, 2), bool)
        self._circles_and_lanes(
            poses,
            np.ones(2, bool),
            np.zeros(2),
            np.ones(2),
            flags,
            pairs,
            pairs.copy(),
            0.0,
            0.0,
            0.1,
            0.1,
            0.1,
            0.0,
        )

    @classmethod
    def from_config(cls, config: ArenaConfig, robot_ids: list[int]) -> CollisionMonitor:
        from stack.occupancy import robot_radius_m

        return cls(config.safety, robot_ids, robot_radius_m(config))

    # ------------------------------------------------------------------ rules
    def rules(
        self, poses: np.ndarray, seen: np.ndarray, active: np.ndarray, t_s: float
    ) -> dict[int, tuple[HoldReason, set[int]]]:
        """The circle rules and the gap rule on (N, 3) poses. The lane a robot drives
        into is ahead of it when the speed this filter last let through was forward
        (or nil), behind it when it was backward."""
        cfg, circles = self.config, self.circles
        heading_sign = np.where(self.last_v < 0, -1.0, 1.0)
        self._speed_when_seen = np.where(seen, np.abs(self.last_v), self._speed_when_seen)
        drift = np.where(seen, 0.0, self._speed_when_seen * (cfg.pose_timeout_s + STOP_LAG_S))
        pairs, lane = self._circles_and_lanes(
            np.ascontiguousarray(poses, np.float64),
            np.ascontiguousarray(seen, np.bool_),
            drift,
            heading_sign,
            self._engaged,
            self._side_latched,
            self._exempt,
            circles.front_offset_m,
            circles.rear_offset_m,
            2 * circles.circle_radius_m,
            2 * circles.circle_radius_m + circles.release_margin_m,
            2 * self.body_radius_m,
            circles.min_gap_m,
        )
        reasons: dict[int, tuple[HoldReason, set[int]]] = {}

        def hold(i: int, reason: HoldReason, by: int) -> None:
            if not active[i]:
                return  # a parked or idle robot has nothing to stop
            if reason != TOO_CLOSE and self._exempt[i, self.index[by]]:
                return  # released from this robot's rules (override or new route)
            current = reasons.get(i)
            if current is None or _rank(reason) > _rank(current[0]):
                reasons[i] = (reason, {by})
            elif current[0] == reason:
                current[1].add(by)

        # A robot yields while the one passing round it is within reach of its
        # circles and not stuck; the passer stays free of its circle rules all
        # that time (only the gap rule binds it). A pass held up for as long as it
        # takes to replan has failed, and the next round of replanning decides anew.
        circle_reach = (
            2 * circles.circle_radius_m
            + circles.release_margin_m
            + 2 * max(circles.front_offset_m, circles.rear_offset_m)
        )
        for j, i in zip(*np.nonzero(self._yielding), strict=True):
            j, i = int(j), int(i)
            held = self.open.get(int(self.ids[i]))
            stuck = held is not None and t_s - held.start_s >= self.circles.replan_after_s
            close = np.hypot(*(poses[i, :2] - poses[j, :2])) < circle_reach
            if active[i] and close and not stuck:
                self._exempt[i, j] = True
                hold(j, YIELD, int(self.ids[i]))
            else:
                self._yielding[j, i] = False

        for i, j in pairs.tolist():  # only the pairs whose circles meet (or a latched side approach)
            if not (active[i] or active[j]):
                continue
            e = self._engaged[i, j]
            ff, fr, rf, rr = e[0, 0], e[0, 1], e[1, 0], e[1, 1]
            side_i = (ff and fr) or (rf and rr)  # a circle of i meets both of j's
            side_j = (ff and rf) or (fr and rr)
            passing = self._exempt[i, j] or self._exempt[j, i]  # released by an operator or a replan
            if (side_i or side_j) and not passing:
                self._side_latched[i, j] = True
            if self._side_latched[i, j]:
                hold(i, SIDE, int(self.ids[j]))
                hold(j, SIDE, int(self.ids[i]))
            elif ff and not (fr or rf or rr):
                hi, lo = (i, j) if self.ids[i] > self.ids[j] else (j, i)
                hold(hi, FRONT_FRONT, int(self.ids[lo]))
            elif fr:
                hold(i, FOLLOWING, int(self.ids[j]))
            elif rf:
                hold(j, FOLLOWING, int(self.ids[i]))

        for i, j in lane.tolist():
            if active[i] and i not in reasons:
                hold(i, TOO_CLOSE, int(self.ids[j]))
        return reasons

    # --------------------------------------------------------------- commands
    def override(self, robot_id: int, t_s: float, how: str = "override") -> None:
        """The operator releases a robot: the rules stop holding it for the robots that
        held it, until their circles part; those robots stay bound by the rules."""
        i = self.index[robot_id]
        held = self.open.get(robot_id)
        for other in held.by if held else ():
            j = self.index[other]
            self._exempt[i, j] = True
            self._side_latched[min(i, j), max(i, j)] = False  # the operator has decided
        self.holds.close(robot_id, t_s, how)

    def replanned(self, robot_id: int, t_s: float) -> None:
        """The robot has a new route around its holders: release it as an override would,
        and have its holders stand still until it has passed (two robots that each
        replan round the other, at once, would meet again on the same side)."""
        held = self.open.get(robot_id)
        self.override(robot_id, t_s, "replanned")
        if held is not None:
            i = self.index[robot_id]
            for other in held.by:
                self._yielding[self.index[other], i] = True

    def due_for_replan(
        self, t_s: float, cooling: set[int] | frozenset[int] = frozenset()
    ) -> list[tuple[int, tuple[int, ...]]]:
        """Robots held by other robots longer than ``replan_after_s``, the lowest id of each
        group first, with the ids of the robots holding them. Robots in ``cooling`` (their
        last attempt found no way round, lately) are left out and do not hold back the
        others of their group: one of those may find a way instead."""
        due = []
        waiting = {
            rid: hold
            for rid, hold in self.open.items()
            if hold.by
            and hold.reason != YIELD
            and rid not in cooling
            and t_s - hold.start_s >= self.circles.replan_after_s
        }
        for rid, hold in sorted(waiting.items()):
            group = {rid, *hold.by}
            if any(other in waiting and other < rid for other in group if other != rid):
                continue  # a lower id in the same knot goes first
            due.append((rid, hold.by))
        return due


def _rank(reason: HoldReason) -> int:
    order = [TOO_CLOSE, FOLLOWING, FRONT_FRONT, SIDE]
    return order.index(reason) if reason in order else len(order)
