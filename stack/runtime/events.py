"""What the mission tells its listeners: state changes, holds, plans, finishes, ticks.

The command surface and the loop publish events on one :class:`EventBus`;
any number of listeners (the run's recorder, the operator console, logs)
subscribe to the kinds they want. Listeners run on the loop's thread, in the
order they subscribed, and must be quick: a console hands events on to its
own thread rather than sending from here.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import numpy as np

    from stack.messages import BatteryReading, Frame
    from stack.perception.types import Observation
    from stack.planning.crossings import Crossing
    from stack.planning.result import PlanResult
    from stack.runtime.records import TickRow
    from stack.safety.holds import Hold


@dataclass(frozen=True, slots=True)
class StateChanged:
    t_s: float
    robot_id: int
    state: str
    previous: str
    reason: str = ""


@dataclass(frozen=True, slots=True)
class RoutePlanned:
    t_s: float
    robot_id: int
    result: PlanResult
    route_m: np.ndarray
    """The waypoints the controller follows (the planned route, prepared for it)."""
    replanned: bool


@dataclass(frozen=True, slots=True)
class CrossingsFound:
    t_s: float
    crossings: list[Crossing]


@dataclass(frozen=True, slots=True)
class HoldChanged:
    """A hold opened (``hold.end_s`` is None) or closed."""

    t_s: float
    hold: Hold


@dataclass(frozen=True, slots=True)
class RobotFinished:
    t_s: float
    robot_id: int
    reached: bool
    reason: str = ""


@dataclass(frozen=True, slots=True)
class DeviceLost:
    """The camera or the radio's coordinator is gone: every robot was sent a stop, and a run
    ends (:meth:`~stack.runtime.mission.Mission.run`)."""

    t_s: float
    what: str
    """"camera" or "coordinator"."""
    why: str

    def as_json(self) -> dict:
        return {"what": self.what, "t_s": round(self.t_s, 3), "why": self.why}


@dataclass(frozen=True, slots=True)
class CommandRefusedEvent:
    t_s: float
    command: str
    reason: str


@dataclass(frozen=True, slots=True)
class BatteryRead:
    reading: BatteryReading


@dataclass(frozen=True, slots=True)
class Ticked:
    """One iteration of the loop is done."""

    t_s: float
    iteration: int
    poses: np.ndarray
    """(N, 3) poses the stack used this tick, in the fleet's order [m, m, rad]."""
    rows: dict[int, TickRow]
    """This tick's record of each robot (empty on a tick the camera watchdog stopped)."""
    frame: Frame | None = None
    observation: Observation | None = None


Event = (
    StateChanged
    | RoutePlanned
    | CrossingsFound
    | HoldChanged
    | RobotFinished
    | CommandRefusedEvent
    | BatteryRead
    | Ticked
    | DeviceLost
)
Listener = Callable[[Any], None]


class EventBus:
    def __init__(self) -> None:
        self._listeners: list[tuple[Listener, tuple[type, ...] | None]] = []

    def subscribe(self, listener: Listener, *kinds: type) -> Callable[[], None]:
        """Call ``listener(event)`` for every event (or those of ``kinds``); returns the
        function that unsubscribes it."""
        entry = (listener, kinds or None)
        self._listeners.append(entry)

        def unsubscribe() -> None:
            if entry in self._listeners:
                self._listeners.remove(entry)

        return unsubscribe

    def publish(self, event: Event) -> None:
        for listener, kinds in list(self._listeners):
            if kinds is None or isinstance(event, kinds):
                listener(event)
