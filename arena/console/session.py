"""The console's mission: one thread that opens it, drives its loop, and ends it.

The thread drives the mission through :class:`~stack.runtime.loop.MissionLoop`
(the loop ``arena run`` drives), with the console's hooks: between ticks, the
browsers' commands (:mod:`arena.console.lanes`, put there by
:mod:`arena.console.dispatch`); after a tick, the state for the pages
(:mod:`arena.console.state_feed`); the mission's events go to the pages as they
come (:mod:`arena.console.listeners`). A mission runs until a reset, a scenario
switch, a reconnect or the console's end; then its robots are stopped, its
results written (:mod:`arena.console.archive`) and the next one opened. A
mission whose tick raises ends the same way, and the console waits for a reset.

Messages go out through ``publish(message)``: a dict (sent as JSON) or bytes (a
JPEG frame, announced by the state message before it).
"""

from __future__ import annotations

import gc
import logging
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future
from pathlib import Path
from typing import TYPE_CHECKING, Any

from arena.console.batteries import BatteryPoll
from arena.console.dispatch import Dispatcher
from arena.console.hello import hello
from arena.console.lanes import CommandLanes
from arena.console.listeners import PageListeners
from arena.console.options import ConsoleOptions
from arena.console.outbound import Error
from arena.console.robot_commands import refused, then
from arena.console.state_feed import StateFeed
from arena.console.twin_controls import TwinControls
from stack.runtime.backend import Backend, BackendUnavailable
from stack.runtime.fleet import CommandRefused
from stack.runtime.loop import CONSOLE, MissionLoop, Pacing

if TYPE_CHECKING:
    from arena.console.archive import ConsoleRun
    from stack.config.schema import ArenaConfig
    from stack.runtime.mission import Mission

__all__ = ["ConsoleOptions", "ConsoleSession"]

log = logging.getLogger(__name__)

Publish = Callable[[dict[str, Any] | bytes], None]

IDLE_WAIT_S = 0.02
"""How long the thread sleeps between two rounds of commands when no mission runs."""


class ConsoleSession:
    def __init__(self, options: ConsoleOptions, publish: Publish, *, lab: bool = False) -> None:
        """``lab``: a lab server is behind the console (the hello says so to the pages)."""
        self.options = options
        self.publish = publish
        self.lab = lab
        self.pacing = Pacing(options.speed)
        self.twin = TwinControls(self.pacing)
        self.error = ""
        """Why there is no mission (a survey that failed, a device missing), or ""."""
        self.ended_by = "console closed"
        """How the last mission ends when the console closes (a signal says which)."""
        self.mission: Mission | None = None
        self.backend: Backend | None = None
        self.config: ArenaConfig | None = None
        self.run: ConsoleRun | None = None
        self.lanes = CommandLanes()
        self.listeners = PageListeners(publish)
        self.on_progress = self.listeners.on_progress
        """A plan's tree as it grows, for the pages (the command handlers' hook)."""
        self.feed = StateFeed(publish, self.listeners, options)
        self._dispatch = Dispatcher(self, self.lanes)
        self._loop: MissionLoop | None = None
        self._scenario = options.scenario
        self._next: tuple[str, Future] | None = None
        """The scenario to open once the running mission has ended, and who waits for it."""
        self._closing = threading.Event()
        self._thread = threading.Thread(target=self._main, name="console-loop", daemon=True)
        self._batteries = BatteryPoll(options.battery_every_s)
        self.ready = threading.Event()
        """Set once the first mission is up (or failed to come up)."""

    @property
    def out(self) -> Path | None:
        return None if self.run is None else self.run.out

    # ------------------------------------------------------------ lifecycle
    def start(self) -> None:
        self._thread.start()
        self.feed.frames.start()

    def close(self, timeout_s: float = 30.0) -> None:
        """End the mission (every robot gets a stop, its results are written) and the threads."""
        self._closing.set()
        loop = self._loop
        if loop is not None:
            loop.stop(self.ended_by)
        if self._thread.is_alive():
            self._thread.join(timeout_s)
        self.feed.frames.close(timeout_s)

    # ------------------------------------------------------- from the web side
    def submit(self, message: Any) -> Future:
        """A validated client message, for the loop's thread; the future holds the reply's
        result (a dict) or the refusal (:class:`~arena.console.dispatch.Dispatcher`)."""
        return self._dispatch.submit(message)

    def hello(self) -> Future:
        """The full picture a newly connected browser needs, built on the loop thread (in the
        urgent lane: a flood of commands never keeps a new page waiting)."""
        return self.lanes.urgent.put(self._hello)

    def download(self) -> Future:
        """The run folder as a zip archive, results written first from a snapshot the loop
        takes; the writing and zipping are done off the loop."""
        run = self.run
        if run is None:
            return refused(f"no mission: {self.error or 'the console is starting'}")
        return run.archive_later(self.lanes.urgent.put)

    def plot_path(self, robot_id: int) -> Path | None:
        return None if self.run is None else self.run.plot_path(robot_id)

    # ------------------------------------------------------------------ thread
    def _main(self) -> None:
        from stack.config import load_config

        try:
            self._open(load_config(self._scenario, profile=self.options.profile))
            self.ready.set()
            while not self._closing.is_set():
                loop = self._loop
                if loop is not None:
                    self._drive(loop)
                else:
                    self.lanes.run_round()
                    self.feed.send(self, idle=True)
                    self._closing.wait(IDLE_WAIT_S)
                if self._next is not None and not self._closing.is_set():
                    self._open_next()
        except Exception as exc:
            log.exception("the console's loop stopped")
            self.error = f"the loop stopped: {exc}"
            self.publish(Error(message=self.error).json_dict())
        finally:
            self.ready.set()
            self._shut()
            refusal = CommandRefused("the console is shutting down")
            self.lanes.fail_pending(refusal)
            if self._next is not None:
                self._next[1].set_exception(refusal)

    def _drive(self, loop: MissionLoop) -> None:
        """Run the mission's loop until it is stopped; then end the mission, its results written."""
        mission = loop.mission
        try:
            report = loop.run()
        except Exception as exc:  # the mission ends (its robots stopped); the console goes on
            log.exception("the console's mission stopped on an error")
            self.error = f"the mission stopped on an error: {exc}; reset to open it again"
            self.publish(Error(message=self.error).json_dict())
            report = mission.report(time.perf_counter() - (self.run.opened_wall if self.run else 0.0))
        if self.run is not None:
            self.run.finish(report, mission.clock.ended_by or "error")
        self._shut()
        if self.error:
            self.publish(self._hello())

    # --------------------------------------------------------------- missions
    def _open(self, config: ArenaConfig) -> None:
        from arena.console.archive import ConsoleRun, open_console_run

        self.error = ""
        self.config = config
        try:
            opened = open_console_run(self.options, config)
        except BackendUnavailable as exc:
            self.error = str(exc)
            log.warning("console: %s", exc)
            self.publish(self._hello())
            return
        backend, mission = opened.backend, opened.mission
        self.backend, self.mission = backend, mission
        self.run = ConsoleRun(opened, self.listeners.plotted)
        self.listeners.listen(mission.bus)
        self.pacing.resume()
        try:
            mission.survey()
            mission.commands.jobs.prestart()
        except Exception as exc:
            self.error = str(exc)
            log.warning("console: %s", exc)
            self._shut()
            self.publish(self._hello())
            return
        loop = MissionLoop(mission, pacing=self.pacing if backend.simulated_clock else None, ending=CONSOLE)
        loop.between_ticks += [self.lanes.run_round, lambda: self._batteries.between_ticks(self.mission)]
        loop.after_tick.append(lambda: self.feed.send(self))
        loop.while_paused.append(lambda: self.feed.send(self, idle=True))
        self._loop = loop
        self.lanes.wake = loop.wake
        self.publish(self._hello())

    def _open_next(self) -> None:
        from stack.config import load_config

        assert self._next is not None
        scenario, waiting = self._next
        self._next = None
        self._shut()
        try:
            self._open(load_config(scenario, profile=self.options.profile))
        except Exception as exc:
            waiting.set_exception(exc)
            raise
        self._scenario = scenario
        if self.mission is None:
            waiting.set_exception(CommandRefused(self.error))
        else:
            waiting.set_result(None)

    def _reopen(self, scenario: str, why: str) -> Future:
        """End the running mission (its robots stopped, its results written) and open
        ``scenario``; the future is done once the new one is up."""
        opened: Future = Future()
        self._next = (scenario, opened)
        if self._loop is not None:
            self._loop.stop(why)
        return opened

    def _shut(self) -> None:
        """Close the mission (its loop has stopped every robot) and its backend, then its run
        folder once its results are written."""
        run = self.run
        self.mission, self.backend, self._loop = None, None, None
        self.lanes.wake = lambda: None
        if run is not None and not run.closed:  # the loop's end closed it; the thread's end finds it so
            run.close()
            # Its loop froze the heap (Mission.settle_heap) and closing thawed it: the mission is
            # garbage in cycles now, freed only by a full collection, which the next mission's
            # freeze would forestall (28 MB a reset kept, bench/bench_console_resets.py).
            gc.collect()

    # ------------------------------------------------------------- commands
    def switch(self, message: Any) -> Future:
        """Reset, another scenario, or the devices opened again (on any backend: on the table
        a reset is a fresh mission and run folder, its robots stopped): checked first (a
        refusal changes nothing), then the running mission ends and the next one opens."""
        from stack.config import ConfigError, load_config

        kind = message.type
        if kind == "reconnect" and self.mission is not None and self.mission.lost is None:
            raise CommandRefused("nothing is lost: the devices are open")
        scenario = message.name if kind == "scenario" else self._scenario
        try:
            load_config(scenario, profile=self.options.profile)
        except ConfigError as exc:
            raise CommandRefused(str(exc)) from None
        reply = {"reconnected": True} if kind == "reconnect" else self.twin.state()
        return then(self._reopen(scenario, kind), lambda _: reply)

    def need_mission(self) -> Mission:
        if self.mission is None:
            raise CommandRefused(f"no mission: {self.error or 'the console is starting'}")
        return self.mission

    def survey(self) -> dict[str, Any]:
        mission = self.need_mission()
        if any(robot.state in ("running", "held") for robot in mission.view().robots):
            raise CommandRefused("stop every robot before surveying the table again")
        mission.survey()
        self.publish(self._hello())
        return {"obstacles": len(mission.snapshot().obstacles)}

    # --------------------------------------------------------------- pages
    def _hello(self) -> dict[str, Any]:
        mission = self.mission
        plots = [] if mission is None else [rid for rid in mission.ids if self.plot_path(rid) is not None]
        return hello(
            self.options,
            scenario=self._scenario,
            config=self.config,
            mission=mission,
            plots=plots,
            error=self.error,
            pacing=self.pacing,
            lab=self.lab,
        )
