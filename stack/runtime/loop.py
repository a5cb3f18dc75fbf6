"""The mission loop: the one place where a mission's ticks happen.

``arena run``, the console, the sweep's and the soak's cells and the tests all
drive a mission through :class:`MissionLoop`, so device loss, confirmed stops,
the timing log and the report are the same whichever way a mission is run.
What differs between them is a hook:

- **pacing** (:class:`Pacing`): as fast as the loop runs (a sweep cell), or
  ``speed`` simulated seconds per wall second (the console on the twin);
  paused, the loop runs its hooks but no tick. On the table the devices pace
  the loop (a tick waits for the camera's frame), and the backend's clock is
  the wall's, so there is nothing to pace;
- **between ticks** (:attr:`MissionLoop.between_ticks`): work done on the
  loop's thread before each tick (an operator's queued commands, a battery
  query); the command surface's own queue (finished routes, commands from
  other threads) always runs there first;
- **after a tick** (:attr:`MissionLoop.after_tick`): a progress bar, the
  console's state for the pages;
- **ends**: a run ends once every robot is settled (done, failed or idle) and
  when a device is lost; the console's loop goes on through both, until
  :meth:`MissionLoop.stop` (a reset, a reconnect, the console closing).

However the loop ends (settled, out of time, a device lost, stopped, an
exception, Ctrl-C), every robot is sent a stop, confirmed where the radio
can, and the report says how it ended.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

from stack.runtime.events import DeviceLost

if TYPE_CHECKING:
    from stack.runtime.commands import CommandSurface
    from stack.runtime.events import EventBus
    from stack.runtime.report import MissionReport
    from stack.runtime.run_clock import RunClock

log = logging.getLogger(__name__)

PAUSED_WAIT_S = 0.02
"""How long a paused loop sleeps between two rounds of its hooks [s wall]."""
RESYNC_BEHIND_S = 0.5
"""Paced, a loop this far behind the wall (a long hook) starts pacing anew rather than race."""


class Pacing:
    """Wall-clock pacing of a simulated clock: ``speed`` simulated seconds per wall second, or
    None for as fast as the loop runs; and whether the loop is paused.

    Set from another thread (the console's web side) as well as the loop's: a change of speed
    or a resume starts pacing anew from where the clocks are then."""

    def __init__(self, speed: float | None = None) -> None:
        self.paused = False
        self._origin: tuple[float, float] | None = None
        self.speed = speed

    @property
    def speed(self) -> float | None:
        return self._speed

    @speed.setter
    def speed(self, speed: float | None) -> None:
        if speed is not None and not (math.isfinite(speed) and speed > 0):
            raise ValueError(f"speed must be a positive number or None, got {speed!r}")
        self._speed = speed
        self._origin = None

    def pause(self) -> None:
        self.paused = True

    def resume(self) -> None:
        self.paused = False
        self._origin = None

    def hold(self, sim_now_s: float, wake: threading.Event) -> None:
        """After a tick: wait until the wall has caught up with ``sim_now_s``, or ``wake`` is set."""
        speed = self._speed
        if speed is None:
            return
        wall = time.perf_counter()
        if self._origin is None:
            self._origin = (sim_now_s, wall)
            return
        sim0, wall0 = self._origin
        ahead = wall0 + (sim_now_s - sim0) / speed - wall
        if ahead > 0:
            wake.wait(ahead)
        elif ahead < -RESYNC_BEHIND_S:
            self._origin = (sim_now_s, wall)


@dataclass(frozen=True)
class Ending:
    """When a loop ends on its own (besides :meth:`MissionLoop.stop` and its duration)."""

    when_settled: bool = True
    """Once every robot is done, failed or idle (a run); False: the operator decides (the console)."""
    on_loss: bool = True
    """When a device is lost (a run); False: the robots are stopped, the loop goes on with what
    is left, and the operator reconnects (the console)."""


RUN = Ending()
CONSOLE = Ending(when_settled=False, on_loss=False)


class Tickable(Protocol):
    """What the loop asks of a mission (:class:`~stack.runtime.mission.Mission`): its
    commands, events and clock, a tick, and its ends."""

    commands: CommandSurface
    bus: EventBus
    clock: RunClock

    @property
    def lost(self) -> DeviceLost | None: ...

    def tick(self) -> None: ...

    def settled(self) -> bool: ...

    def settle_heap(self) -> None: ...

    def stop_robots(self) -> None: ...

    def wind_up(self, now: float, why: str | None) -> None: ...

    def report(self, wall_s: float, now_s: float | None = None) -> MissionReport: ...


class MissionLoop:
    """Drives one mission: ``run`` ticks it until it ends (:class:`Ending`), then stops every
    robot. Hooks are plain callables, appended before :meth:`run`."""

    def __init__(self, mission: Tickable, *, pacing: Pacing | None = None, ending: Ending = RUN) -> None:
        self.mission = mission
        self.pacing = pacing
        """None: ticks back to back (the twin as fast as it runs; the table at its devices' pace)."""
        self.ending = ending
        self.between_ticks: list[Callable[[], object]] = []
        self.after_tick: list[Callable[[], object]] = []
        self.while_paused: list[Callable[[], object]] = []
        self._stop = threading.Event()
        self._wake = threading.Event()
        self._stopped_by = ""
        self.running = False
        """True from the first tick until every robot has been sent its stop at the end."""
        if not ending.on_loss:
            mission.bus.subscribe(self._on_lost, DeviceLost)
        mission.commands.plans_below_loop_while(self.keeps_wall_time)

    def keeps_wall_time(self) -> bool:
        """Whether the loop keeps the wall's time: on a table (its clock is the wall's), or on
        a twin paced to a speed; not on a twin ticking as fast as it can. (The console's pace
        changes while it runs: asked when needed.)"""
        pacing = self.pacing
        return not self.mission.clock.simulated or (pacing is not None and pacing.speed is not None)

    def stop(self, why: str) -> None:
        """End the loop before its next tick (from any thread); ``why`` is how it ended."""
        self._stopped_by = self._stopped_by or why
        self._stop.set()
        self._wake.set()

    def wake(self) -> None:
        """Cut short the loop's wait for the wall (pacing, or a pause), from any thread: what
        was queued for it (an operator's stop) runs now, not after a slow twin's next tick."""
        self._wake.set()

    def run(
        self, duration_s: float = math.inf, progress: Callable[[float], None] | None = None
    ) -> MissionReport:
        """Loop until the mission ends, or ``duration_s`` of backend time passes; returns the
        report. ``progress`` gets the time since the start after every tick."""
        mission, clock = self.mission, self.mission.clock
        mission.settle_heap()
        wall = time.perf_counter()
        clock.begin()
        self.running = True
        ended_by: str | None = None
        try:
            ended_by = self._loop(duration_s, progress)
        finally:
            now = clock.now()
            mission.stop_robots()
            why = f"time ran out after {duration_s:.0f} s" if ended_by == "time ran out" else ended_by
            mission.wind_up(now, why)
            self.running = False
        clock.end(ended_by)
        return mission.report(time.perf_counter() - wall, now)

    def _loop(self, duration_s: float, progress: Callable[[float], None] | None) -> str:
        mission, pacing, ending = self.mission, self.pacing, self.ending
        commands, clock = mission.commands, mission.clock
        while True:
            for hook in self.between_ticks:
                hook()
            commands.run_pending()
            if self._stop.is_set():
                return self._stopped_by
            if pacing is not None and pacing.paused:
                for hook in self.while_paused:
                    hook()
                self._nap(PAUSED_WAIT_S)
                continue
            if clock.since_start() >= duration_s:
                return "time ran out"
            if ending.when_settled and mission.settled():
                return "finished"
            mission.tick()
            if ending.on_loss and mission.lost is not None:
                return f"{mission.lost.what} lost"
            for hook in self.after_tick:
                hook()
            if progress is not None:
                progress(clock.since_start())
            if pacing is not None:
                self._wake.clear()
                pacing.hold(clock.now(), self._wake)

    def _nap(self, seconds: float) -> None:
        self._wake.clear()
        self._wake.wait(seconds)

    def _on_lost(self, event: DeviceLost) -> None:
        """A loop that goes on after a loss: every robot stops where it is (routed robots stay
        routed, to start again once the devices are back), confirmed where the radio still
        can. (A loop that ends on a loss stops them as it ends.)"""
        self.mission.commands.stop_all()
        if event.what != "coordinator":
            self.mission.stop_robots()
