"""Holds: why a robot may not move, who caused it, and how long it lasted.

Every safety filter keeps its holds in a :class:`HoldBook`: the open hold of
each robot (at most one) and the log of every hold of the run, with its
cause, the robots that caused it, its start and end and how it ended. The
filter alone opens and closes holds; the mission, the console and the report
only read them.

A hold's cause is a :class:`HoldReason`: its name, the line an operator reads,
the colour the console draws a robot so held in, and what it forbids. The list
is open: a filter declares the reasons it raises beside its rules (its
``hold_reasons``), and :func:`stack.safety.registry.hold_reasons` collects
them from every registered filter for the console's page, which knows no
reason by name.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterable
from dataclasses import dataclass

NAME = re.compile(r"^[a-z][a-z0-9_]*$")
COLOUR = re.compile(r"^#(?:[0-9a-fA-F]{3}|[0-9a-fA-F]{6})$")


@dataclass(frozen=True)
class HoldReason:
    """Why a robot is held, as the filter or rule that raises it declares it."""

    name: str
    """How the page, the logs and the results name it: lower case, digits and ``_``."""
    label: str
    """What an operator reads of it."""
    colour: str
    """The colour (``#rgb`` or ``#rrggbb``) the console draws a robot so held in."""
    stops: bool = True
    """The robot may not move at all; False: it only may not drive forward (it may turn)."""
    own_state: bool = False
    """A hold for the robot's own state (where it is is not known, or it cannot be told): it
    may not move even to make way for another."""

    def __post_init__(self) -> None:
        if not NAME.match(self.name):
            raise ValueError(f"hold reason {self.name!r}: a name is lower case letters, digits and '_'")
        if not self.label:
            raise ValueError(f"hold reason {self.name!r}: its label is empty")
        if not COLOUR.match(self.colour):
            raise ValueError(f"hold reason {self.name!r}: colour {self.colour!r}, expected #rgb or #rrggbb")

    def as_json(self) -> dict[str, str | bool]:
        return {"name": self.name, "label": self.label, "colour": self.colour, "stops": self.stops}


# Every filter's watchdogs (stack.safety.base) and the mission's camera watchdog
STALE_POSE = HoldReason("stale_pose", "no recent pose", "#000", own_state=True)
CAMERA = HoldReason("camera", "the camera stopped", "#000", own_state=True)
RADIO = HoldReason("radio", "its radio frames keep failing", "#000", own_state=True)

WATCHDOGS = (STALE_POSE, CAMERA, RADIO)
"""The reasons every filter may raise, whatever its rules (:class:`~stack.safety.base.SafetyFilter`)."""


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
        return self.reason.stops

    def as_json(self) -> dict:
        return {
            "robot_id": self.robot_id,
            "reason": self.reason.name,
            "by": list(self.by),
            "start_s": round(self.start_s, 3),
            "end_s": None if self.end_s is None else round(self.end_s, 3),
            "duration_s": None if self.duration_s is None else round(self.duration_s, 3),
            "ended_by": self.ended_by,
        }


class UndeclaredReason(ValueError):
    """A filter held a robot for a reason it did not declare (its ``hold_reasons``): the page
    would have no colour for it, the results no line."""


class HoldBook:
    """The open holds and the log of one run, for robots known by id. ``reasons``: the ones
    its filter declared; a hold for any other is refused (:class:`UndeclaredReason`)."""

    def __init__(self, robot_ids: list[int], reasons: Iterable[HoldReason] | None = None) -> None:
        self.ids = list(robot_ids)
        self.reasons = None if reasons is None else frozenset(reasons)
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
        if self.reasons is not None and hold.reason not in self.reasons:
            declared = ", ".join(sorted(r.name for r in self.reasons))
            raise UndeclaredReason(
                f"robot {hold.robot_id} held for {hold.reason.name!r}, a reason its filter did not "
                f"declare (its hold_reasons and the watchdogs': {declared})"
            )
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
