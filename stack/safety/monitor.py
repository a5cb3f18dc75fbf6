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

- a moving robot never drives on into a robot in its lane ahead nearer than
  ``min_gap_m`` (a head-on meeting, a robot parked on the route): it may only
  turn; this alone keeps bodies from touching;
- a robot held longer than ``replan_after_s`` is reported as due for a new
  route around the robots that hold it; once it has one, their rules stop
  holding it until the circles part (the gap rule stays), while they stay
  bound and wait for it to pass. In a group held by each other, the lowest id
  replans first.

Every hold, its cause, who caused it, its duration and how it ended is kept.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np

from stack.config.schema import SafetyConfig


class HoldReason(Enum):
    FRONT_FRONT = "front-front: the higher id gives way"
    FOLLOWING = "following: the follower waits"
    SIDE = "side approach: both wait for the operator"
    TOO_CLOSE = "another robot is right ahead"
    STALE_POSE = "no recent pose"
    CAMERA = "the camera stopped"
    RADIO = "its radio frames keep failing"


STOPPING = {
    HoldReason.RADIO,
    HoldReason.FRONT_FRONT,
    HoldReason.FOLLOWING,
    HoldReason.SIDE,
    HoldReason.STALE_POSE,
    HoldReason.CAMERA,
}
"""Holds that stop the robot; TOO_CLOSE only stops it from driving forward."""


@dataclass
class Hold:
    robot_id: int
    reason: HoldReason
    by: tuple[int, ...]
    start_s: float
    end_s: float | None = None
    ended_by: str | None = None
    """"cleared", "override", "replanned" or "run ended"."""

    @property
    def duration_s(self) -> float | None:
        return None if self.end_s is None else self.end_s - self.start_s

    def as_json(self) -> dict:
        return {
            "robot_id": self.robot_id,
            "reason": self.reason.name.lower(),
            "by": list(self.by),
            "start_s": round(self.start_s, 3),
            "end_s": None if self.end_s is None else round(self.end_s, 3),
            "duration_s": None if self.duration_s is None else round(self.duration_s, 3),
            "ended_by": self.ended_by,
        }


class CollisionMonitor:
    def __init__(self, config: SafetyConfig, robot_ids: list[int], body_radius_m: float) -> None:
        self.config = config
        self.ids = np.array(robot_ids, dtype=int)
        self._index = {rid: k for k, rid in enumerate(robot_ids)}
        n = len(robot_ids)
        self.body_radius_m = body_radius_m
        # engaged[i, j, a, b]: circle a of i meets circle b of j (a, b: 0 front, 1 rear), with hysteresis
        self._engaged = np.zeros((n, n, 2, 2), bool)
        self._side_latched = np.zeros((n, n), bool)
        self._exempt = np.zeros((n, n), bool)
        self.open: dict[int, Hold] = {}
        self.log: list[Hold] = []
        self.stop = np.zeros(n, bool)
        """This tick: the robot must not move at all."""
        self.no_forward = np.zeros(n, bool)
        """This tick: the robot may turn but not drive forward."""

    # ------------------------------------------------------------------ update
    def update(
        self,
        poses: np.ndarray,
        seen: np.ndarray,
        active: np.ndarray,
        heading_sign: np.ndarray,
        t_s: float,
        reachable: np.ndarray | None = None,
    ) -> None:
        """Apply the rules to (N, 3) poses. ``seen``: the pose is fresh; ``active``: the robot
        is following a route; ``heading_sign``: +1 when its last command drove forward, -1 back;
        ``reachable``: False for a robot whose radio frames keep failing."""
        cfg = self.config
        n = len(self.ids)
        if self._all_far_apart(poses) and not self._engaged.any() and not self._side_latched.any():
            # No circles can meet and no robot is in another's lane: only the watchdog reasons.
            reasons = {
                i: (
                    HoldReason.RADIO if reachable is not None and not reachable[i] else HoldReason.STALE_POSE,
                    set(),
                )
                for i in range(n)
                if active[i] and (not seen[i] or (reachable is not None and not reachable[i]))
            }
            self._exempt[:] = False
            self._finish(reasons, t_s)
            return
        c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
        ahead = np.column_stack([c, s])
        centres = np.stack(
            [poses[:, :2] + cfg.front_offset_m * ahead, poses[:, :2] - cfg.rear_offset_m * ahead], axis=1
        )  # (N, 2 circles, 2)
        gap = np.linalg.norm(
            centres[:, None, :, None, :] - centres[None, :, None, :, :], axis=-1
        )  # (N,N,2,2)
        meet = gap < 2 * cfg.circle_radius_m
        part = gap > 2 * cfg.circle_radius_m + cfg.release_margin_m
        self._engaged = (self._engaged | meet) & ~part
        both_seen = seen[:, None] & seen[None, :]
        engaged = self._engaged & both_seen[..., None, None]
        np.fill_diagonal(self._exempt, False)
        apart = ~self._engaged.any(axis=(2, 3))
        self._exempt &= ~apart  # an exemption ends once the pair's circles part

        reasons: dict[int, tuple[HoldReason, set[int]]] = {}

        def hold(i: int, reason: HoldReason, by: int) -> None:
            if not active[i]:
                return  # a parked or idle robot has nothing to stop
            if reason != HoldReason.TOO_CLOSE and self._exempt[i, self._index[by]]:
                return  # released from this robot's rules (override or new route)
            current = reasons.get(i)
            if current is None or _rank(reason) > _rank(current[0]):
                reasons[i] = (reason, {by})
            elif current[0] == reason:
                current[1].add(by)

        pairs = np.argwhere(np.triu(engaged.any(axis=(2, 3)) | self._side_latched, 1))
        for i, j in pairs:  # only the pairs whose circles meet (or a latched side approach)
            i, j = int(i), int(j)
            if not (active[i] or active[j]):
                continue
            e = engaged[i, j]
            ff, fr, rf, rr = e[0, 0], e[0, 1], e[1, 0], e[1, 1]
            side_i = (ff and fr) or (rf and rr)  # a circle of i meets both of j's
            side_j = (ff and rf) or (fr and rr)
            if side_i or side_j:
                self._side_latched[i, j] = True
            if self._side_latched[i, j]:
                hold(i, HoldReason.SIDE, int(self.ids[j]))
                hold(j, HoldReason.SIDE, int(self.ids[i]))
            elif ff and not (fr or rf or rr):
                hi, lo = (i, j) if self.ids[i] > self.ids[j] else (j, i)
                hold(hi, HoldReason.FRONT_FRONT, int(self.ids[lo]))
            elif fr:
                hold(i, HoldReason.FOLLOWING, int(self.ids[j]))
            elif rf:
                hold(j, HoldReason.FOLLOWING, int(self.ids[i]))

        # the gap rule: never drive on into a body in the lane ahead. Driving
        # straight, a robot sweeps a lane two body radii wide; another body touches
        # it only if its centre is within 2 r of the lane's middle line.
        travel = heading_sign[:, None] * ahead
        offset = poses[None, :, :2] - poses[:, None, :2]  # [i, j] = j relative to i
        along = (offset * travel[:, None, :]).sum(-1)
        across = np.abs(offset[..., 0] * travel[:, None, 1] - offset[..., 1] * travel[:, None, 0])
        reach = 2 * self.body_radius_m
        in_lane = (along > 0) & (along < reach + cfg.min_gap_m) & (across < reach) & both_seen
        np.fill_diagonal(in_lane, False)
        for i, j in zip(*np.nonzero(in_lane), strict=True):
            if active[i] and i not in reasons:
                hold(int(i), HoldReason.TOO_CLOSE, int(self.ids[j]))

        for i in range(n):
            if active[i] and not seen[i]:
                reasons[i] = (HoldReason.STALE_POSE, set())
            if active[i] and reachable is not None and not reachable[i]:
                reasons[i] = (HoldReason.RADIO, set())

        self._finish(reasons, t_s)

    def _all_far_apart(self, poses: np.ndarray) -> bool:
        """True when every two robots are further apart than any rule can reach."""
        if len(poses) < 2:
            return True
        cfg = self.config
        reach = max(
            2 * cfg.circle_radius_m + cfg.release_margin_m + 2 * max(cfg.front_offset_m, cfg.rear_offset_m),
            4 * self.body_radius_m + cfg.min_gap_m,
        )
        d = poses[:, None, :2] - poses[None, :, :2]
        far = (d[..., 0] ** 2 + d[..., 1] ** 2) > reach**2
        np.fill_diagonal(far, True)
        return bool(far.all())

    def _finish(self, reasons: dict[int, tuple[HoldReason, set[int]]], t_s: float) -> None:
        self._record(reasons, t_s)
        self.stop[:] = False
        self.no_forward[:] = False
        for i, (reason, _) in reasons.items():
            if reason in STOPPING:
                self.stop[i] = True
            else:
                self.no_forward[i] = True

    def _record(self, reasons: dict[int, tuple[HoldReason, set[int]]], t_s: float) -> None:
        for i, rid in enumerate(self.ids):
            rid = int(rid)
            now = reasons.get(i)
            held = self.open.get(rid)
            if held is not None and (now is None or now[0] != held.reason):
                self._close(rid, t_s, "cleared")
                held = None
            if now is not None and held is None:
                record = Hold(rid, now[0], tuple(sorted(now[1])), t_s)
                self.open[rid] = record
                self.log.append(record)

    def _close(self, robot_id: int, t_s: float, how: str) -> None:
        record = self.open.pop(robot_id, None)
        if record is not None:
            record.end_s = t_s
            record.ended_by = how

    # --------------------------------------------------------------- commands
    def override(self, robot_id: int, t_s: float) -> None:
        """The operator releases a robot: the rules stop holding it for the robots that
        held it, until their circles part; those robots stay bound by the rules."""
        i = self._index[robot_id]
        held = self.open.get(robot_id)
        for other in held.by if held else ():
            j = self._index[other]
            self._exempt[i, j] = True
            self._side_latched[min(i, j), max(i, j)] = False  # the operator has decided
        self._close(robot_id, t_s, "override")

    def replanned(self, robot_id: int, t_s: float) -> None:
        """The robot has a new route around its holders: release it as an override would."""
        held = self.open.get(robot_id)
        self.override(robot_id, t_s)
        if held is not None:
            held.ended_by = "replanned"

    def due_for_replan(self, t_s: float) -> list[tuple[int, tuple[int, ...]]]:
        """Robots held by other robots longer than ``replan_after_s``, the lowest id of each
        group first, with the ids of the robots holding them."""
        due = []
        waiting = {
            rid: hold
            for rid, hold in self.open.items()
            if hold.by and t_s - hold.start_s >= self.config.replan_after_s
        }
        for rid, hold in sorted(waiting.items()):
            group = {rid, *hold.by}
            if any(other in waiting and other < rid for other in group if other != rid):
                continue  # a lower id in the same knot goes first
            due.append((rid, hold.by))
        return due

    def release(self, robot_id: int, t_s: float) -> None:
        """The robot has arrived (or was taken off its route): end its hold as cleared."""
        self._close(robot_id, t_s, "cleared")

    def end(self, t_s: float) -> None:
        for rid in list(self.open):
            self._close(rid, t_s, "run ended")

    def stop_for(self, robot_id: int, reason: HoldReason, t_s: float) -> None:
        """Record a hold imposed from outside the rules (camera or pose watchdog)."""
        held = self.open.get(robot_id)
        if held is None or held.reason != reason:
            self._close(robot_id, t_s, "cleared")
            record = Hold(robot_id, reason, (), t_s)
            self.open[robot_id] = record
            self.log.append(record)


def _rank(reason: HoldReason) -> int:
    order = [HoldReason.TOO_CLOSE, HoldReason.FOLLOWING, HoldReason.FRONT_FRONT, HoldReason.SIDE]
    return order.index(reason) if reason in order else len(order)
