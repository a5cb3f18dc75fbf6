"""The robots' states and the one table of what each operator command may do from each.

A robot is idle (no route), routed, running (following its route), manual
(driven by hand), done or failed. "Held" is not a state of its own: it is a
running robot that the safety filter stops this tick, and only the filter
knows that (it owns holds); :meth:`Fleet.shown` puts the two together as the
operator sees them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum
from typing import TYPE_CHECKING

import numpy as np

from stack.runtime.events import EventBus, StateChanged

if TYPE_CHECKING:
    from stack.control.route import RouteProgress
    from stack.planning.result import PlanResult
    from stack.safety.holds import Hold


class RobotState(Enum):
    IDLE = "idle"
    ROUTED = "routed"
    RUNNING = "running"
    MANUAL = "manual"
    DONE = "done"
    FAILED = "failed"


HELD = "held"
"""How a running robot that the safety filter stops is shown."""


class CommandRefused(ValueError):
    """An operator command that does not fit the robot or its state; the message says why."""


@dataclass(frozen=True)
class Rule:
    """Which shown states a command is accepted from, and what a refusal says."""

    accepted: frozenset[str]
    refusal: str
    """Formatted with ``robot`` and ``state``."""
    hints: dict[str, str] = field(default_factory=dict)
    """Extra words for the refusal from some states."""
    to: RobotState | None = None
    """The state an accepted command leads to (None: it depends on the command's outcome:
    a plan routes or fails the robot, a stop leaves it routed or idle, an override leaves
    it running)."""


_STOPPED = frozenset({"idle", "routed", "done", "failed"})

RULES: dict[str, Rule] = {
    "plan": Rule(_STOPPED, "robot {robot} is {state}: stop it before planning a new route"),
    "start": Rule(
        frozenset({"routed"}),
        "robot {robot} is {state}, not routed",
        {"idle": ": plan a route first", "done": ": plan a route first"},
        RobotState.RUNNING,
    ),
    "stop": Rule(frozenset({"running", HELD, "manual"}), "robot {robot} is {state}: it is not moving"),
    "override": Rule(
        frozenset({HELD}), "robot {robot} is {state}: only a robot held by the monitor can be overridden"
    ),
    "drive": Rule(
        _STOPPED | {"manual"},
        "robot {robot} is {state}: stop it before driving it by hand",
        to=RobotState.MANUAL,
    ),
}
"""The operator's commands against the robots' states (refusal texts are part of the contract)."""


@dataclass
class RobotSlot:
    robot_id: int
    goal_m: np.ndarray | None
    state: RobotState = RobotState.IDLE
    reason: str = ""
    """Why the robot failed."""
    plan: PlanResult | None = None
    """The route it follows now (after any replanning)."""
    first_plan: PlanResult | None = None
    """The route it was first given."""
    progress: RouteProgress | None = None
    finished_s: float | None = None
    """When it reached its goal, from the start of the run [s]."""
    manual: tuple[float, float, float] | None = None
    """(v [m/s], w [rad/s], until_s) of the last manual drive command."""
    replans: int = 0
    next_replan_s: float = -math.inf
    """A failed replanning attempt is not repeated before this time."""


class Fleet:
    def __init__(self, robot_ids: list[int], goals: dict[int, np.ndarray | None], bus: EventBus) -> None:
        self.ids = list(robot_ids)
        self.index = {rid: k for k, rid in enumerate(robot_ids)}
        self.slots = {rid: RobotSlot(rid, goals.get(rid)) for rid in robot_ids}
        self.bus = bus

    def slot(self, robot_id: int) -> RobotSlot:
        if robot_id not in self.slots:
            raise CommandRefused(f"no robot {robot_id}: the robots are {self.ids}")
        return self.slots[robot_id]

    def shown(self, robot_id: int, holds: dict[int, Hold]) -> str:
        """The state as the operator sees it: "held" for a running robot the filter stops."""
        slot = self.slots[robot_id]
        hold = holds.get(robot_id)
        if slot.state == RobotState.RUNNING and hold is not None and hold.stops:
            return HELD
        return slot.state.value

    def check(self, command: str, robot_id: int, holds: dict[int, Hold]) -> RobotSlot:
        """The robot's slot if ``command`` fits its shown state; else :class:`CommandRefused`."""
        slot = self.slot(robot_id)
        rule = RULES[command]
        state = self.shown(robot_id, holds)
        if state not in rule.accepted:
            raise CommandRefused(rule.refusal.format(robot=robot_id, state=state) + rule.hints.get(state, ""))
        return slot

    def apply(self, command: str, robot_id: int, t_s: float) -> None:
        """Move the robot to the state an accepted ``command`` leads to."""
        to = RULES[command].to
        assert to is not None, f"{command} decides its state from its outcome"
        self.move(robot_id, to, t_s)

    def move(self, robot_id: int, state: RobotState, t_s: float, reason: str = "") -> None:
        slot = self.slots[robot_id]
        previous = slot.state
        slot.state = state
        if state == RobotState.FAILED:
            slot.reason = reason
        elif state != previous:
            slot.reason = ""
        if state != previous:
            self.bus.publish(StateChanged(t_s, robot_id, state.value, previous.value, reason))

    def running(self) -> np.ndarray:
        """True for robots following their routes, in the fleet's order."""
        return np.array([self.slots[rid].state == RobotState.RUNNING for rid in self.ids])

    def settled(self) -> bool:
        """Nothing left to drive: every robot is done, failed or idle."""
        return all(
            s.state in (RobotState.DONE, RobotState.FAILED, RobotState.IDLE) for s in self.slots.values()
        )
