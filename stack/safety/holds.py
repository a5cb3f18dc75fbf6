"""Holds: why a robot may not move, who caused it, and how long it lasted.

Every safety filter keeps its holds in a :class:`HoldBook`: the open hold of
each robot (at most one) and the log of every hold of the run, with its
cause, the robots that caused it, its start and end and how it ended. The
filter alone opens and closes holds; the mission, the console and the report
only read them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from enum import Enum


class HoldReason(Enum):
    FRONT_FRONT = "front-front: the higher id gives way"
    FOLLOWING = "following: the follower waits"
    SIDE = "side approach: both wait for the operator"
    TOO_CLOSE = "another robot is right ahead"
    YIELD = "another robot is passing round it"
    STALE_POSE = "no recent pose"
    CAMERA = "the camera stopped"
    RADIO = "its radio frames keep failing"


STOPPING = {
    HoldReason.YIELD,
    HoldReason.RADIO,
    HoldReason.FRONT_FRONT,
    HoldReason.FOLLOWING,
    HoldReason.SIDE,
    HoldReason.STALE_POSE,
    HoldReason.CAMERA,
}
"""Holds that stop the robot; TOO_CLOSE only stops it from driving forward."""

OWN_STATE = {HoldReason.STALE_POSE, HoldReason.CAMERA, HoldReason.RADIO}
"""Holds for the robot's own state (where it is is not known, or it cannot be told): it may
not move even to make way for another."""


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

    @property
    def stops(self) -> bool:
        """The robot may not move at all (not only not drive forward)."""
        return self.reason in STOPPING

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


class HoldBook:
    """The open holds and the log of one run, for robots known by id."""

    def __init__(self, robot_ids: list[int]) -> None:
        self.ids = list(robot_ids)
        self.open: dict[int, Hold] = {}
        self.log: list[Hold] = []
        self.on_change: Callable[[Hold], None] | None = None
        """Called with each hold as it opens and as it closes (the mission publishes it)."""

    def record(self, reasons: dict[int, tuple[HoldReason, set[int]]], t_s: float) -> None:
        """This tick's reasons by robot id: a changed reason closes the old hold and opens a new one."""
        if not reasons and not self.open:
            return
        for rid in self.ids:
            now = reasons.get(rid)
            held = self.open.get(rid)
            if held is not None and (now is None or now[0] != held.reason):
                self.close(rid, t_s, "cleared")
                held = None
            if now is not None and held is None:
                self._open(Hold(rid, now[0], tuple(sorted(now[1])), t_s))

    def impose(self, robot_id: int, reason: HoldReason, t_s: float) -> None:
        """A hold from outside the rules (the camera watchdog)."""
        held = self.open.get(robot_id)
        if held is None or held.reason != reason:
            self.close(robot_id, t_s, "cleared")
            self._open(Hold(robot_id, reason, (), t_s))

    def _open(self, hold: Hold) -> None:
        self.open[hold.robot_id] = hold
        self.log.append(hold)
        if self.on_change is not None:
            self.on_change(hold)

    def close(self, robot_id: int, t_s: float, how: str) -> Hold | None:
        record = self.open.pop(robot_id, None)
        if record is not None:
            record.end_s = t_s
            record.ended_by = how
            if self.on_change is not None:
                self.on_change(record)
        return record

    def end(self, t_s: float) -> None:
        """The run is over: every open hold ends."""
        for rid in list(self.open):
            self.close(rid, t_s, "run ended")
