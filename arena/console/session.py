"""The console's mission: one thread that opens it, drives its loop, and ends it.

The thread drives the mission through :class:`~stack.runtime.loop.MissionLoop`
(the loop ``arena run`` drives), with the console's hooks: between ticks, the
browsers' commands; after a tick, the state for the pages. A mission runs
until a reset, a scenario switch, a reconnect or the console's end; then its
robots are stopped, its results written (:mod:`arena.console.archive`) and the
next one opened. A mission whose tick raises ends the same way, and the
console waits for a reset.

Commands come in two lanes. Stops (``stop_all``, ``stop``) go in the urgent
lane: run first at the next round of the loop, never refused for load, and
a paced twin's wait is cut short for them. Everything else waits in a bounded
queue, a few per round, and is refused at once, saying so, when it is full.

Frames are JPEG-encoded on a second thread (:mod:`arena.console.frames`),
only while a browser watches, at ``frame_hz``: the loop never waits for a
browser. Messages go out through
``publish(message)``: a dict (sent as JSON) or bytes (a JPEG frame, announced
by the state message before it).
"""

from __future__ import annotations

import gc
import logging
import math
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from arena.console.command_table import COMMANDS
from arena.console.frames import FrameEncoder
from arena.console.outbound import Crossings, Error, Finished, Hello, Hold, Lost, Plot, Route, State, Tree
from arena.console.robot_commands import forward, refused, then
from arena.console.twin_controls import TwinControls
from stack.runtime.backend import Backend, BackendOptions, BackendUnavailable
from stack.runtime.call_queue import CallQueue, QueueFull
from stack.runtime.events import CrossingsFound, DeviceLost, HoldChanged, RobotFinished, RoutePlanned, Ticked
from stack.runtime.fleet import CommandRefused
from stack.runtime.loop import CONSOLE, MissionLoop, Pacing

if TYPE_CHECKING:
    from arena.console.archive import ConsoleRun
    from arena.console.command_table import ConsoleCommand
    from stack.config.schema import ArenaConfig
    from stack.messages import Frame
    from stack.planning.search import SearchProgress
    from stack.runtime.mission import Mission

log = logging.getLogger(__name__)

Publish = Callable[[dict[str, Any] | bytes], None]

"""Commands that go ahead of every queue."""
QUEUE_LIMIT = 64
"""Commands (other than stops) waiting for the loop, from every browser together."""
PER_ROUND = 8
"""Queued commands the loop runs between two ticks: a burst is spread over ticks, not one gap."""
TREE_EVERY_S = 0.5
"""Shortest wall time between two trees sent to the pages while a plan grows one."""
IDLE_WAIT_S = 0.02
"""How long the thread sleeps between two rounds of commands when no mission runs."""


@dataclass(frozen=True, kw_only=True)
class ConsoleOptions:
    scenario: str
    profile: str | None = None
    """Laid over every scenario the console opens (``--profile``)."""
    backend: str = "twin"
    backend_options: BackendOptions = field(default_factory=BackendOptions)
    speed: float | None = 1.0
    """Twin: simulated seconds per wall second; None runs as fast as the loop can."""
    frame_hz: float = 15.0
    """Camera frames (and state messages) sent to the browsers per wall second."""
    jpeg_quality: int = 70
    frame_width_px: int = 960
    """Frames are scaled to this width for the browser."""
    out_root: Path = Path("runs")
    battery_every_s: float = 10.0
    """Ask every robot for its battery this often (wall time), as the reference's GUI showed it."""
    controller: str | None = None
    """The controller every mission drives with (``--controller``); None: the config's."""
    safety: str | None = None
    """The safety filter (``--safety``); None: the config's."""


class ConsoleSession:
    def __init__(self, options: ConsoleOptions, publish: Publish, *, lab: bool = False) -> None:
        """``lab``: a lab server is behind the console (the hello says so to the pages)."""
        self.options = options
        self.publish = publish
        self.lab = lab
        self.watchers = 0
        """Browsers connected (frames are encoded only while there is one)."""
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
        self._loop: MissionLoop | None = None
        self._scenario = options.scenario
        self._next: tuple[str, Future] | None = None
        """The scenario to open once the running mission has ended, and who waits for it."""
        self._urgent = CallQueue()
        self._urgent_lock = threading.Lock()
        self._urgent_pending: dict[tuple, Future] = {}
        self._controls = CallQueue(QUEUE_LIMIT)
        self._closing = threading.Event()
        self._thread = threading.Thread(target=self._main, name="console-loop", daemon=True)
        self._frames = FrameEncoder(publish, options.frame_width_px, options.jpeg_quality)
        self._last_frame: Frame | None = None
        self._batteries_asked_s = -math.inf
        self._last_sent_s = -math.inf
        self._tree_sent_s = -math.inf
        self.ready = threading.Event()
        """Set once the first mission is up (or failed to come up)."""

    @property
    def out(self) -> Path | None:
        return None if self.run is None else self.run.out

    # ------------------------------------------------------------ lifecycle
    def start(self) -> None:
        self._thread.start()
        self._frames.start()

    def close(self, timeout_s: float = 30.0) -> None:
        """End the mission (every robot gets a stop, its results are written) and the threads."""
        self._closing.set()
        loop = self._loop
        if loop is not None:
            loop.stop(self.ended_by)
        if self._thread.is_alive():
            self._thread.join(timeout_s)
        self._frames.close(timeout_s)

    # ------------------------------------------------------- from the web side
    def submit(self, message: Any) -> Future:
        """Queue a validated client message for the loop thread; the future holds the reply's
        result (a dict) or the refusal. A plan's reply comes when the plan is installed, while
        the loop goes on ticking."""
        command = COMMANDS[message.type]
        if command.urgent:
            return self._urgently(message, command)
        try:
            queued = self._controls.put(lambda: command.run(self, message))
        except QueueFull:
            return refused(
                f"busy: {QUEUE_LIMIT} commands are waiting for the loop; this one was not queued"
                " (stops always are)"
            )
        reply: Future = Future()

        def answered(queued: Future) -> None:
            error = queued.exception()
            if error is not None:
                reply.set_exception(error)
            elif isinstance(queued.result(), Future):  # a plan, a reset: answered once it is done
                forward(queued.result(), reply)
            else:
                reply.set_result(queued.result())

        queued.add_done_callback(answered)
        return reply

    def _urgently(self, message: Any, command: ConsoleCommand) -> Future:
        """A stop, ahead of every queue. The same stop asked again before it ran shares its
        future (a flood of stops costs one)."""
        key = (message.type, getattr(message, "robot", None))
        with self._urgent_lock:
            pending = self._urgent_pending.get(key)
            if pending is not None:
                return pending

            def run() -> dict[str, Any] | Future:
                with self._urgent_lock:
                    self._urgent_pending.pop(key, None)
                return command.run(self, message)

            future = self._urgent.put(run)
            self._urgent_pending[key] = future
        loop = self._loop
        if loop is not None:
            loop.wake()
        return future

    def hello(self) -> Future:
        """The full picture a newly connected browser needs, built on the loop thread (in the
        urgent lane: a flood of commands never keeps a new page waiting)."""
        return self._urgent.put(self._hello)

    def download(self) -> Future:
        """The run folder as a zip archive, results written first from a snapshot the loop
        takes; the writing and zipping are done off the loop."""
        run = self.run
        if run is None:
            return refused(f"no mission: {self.error or 'the console is starting'}")
        return run.archive_later(self._urgent.put)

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
                    self._take_commands()
                    self._send_state(idle=True)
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
            self._controls.fail_pending(refusal)
            self._urgent.fail_pending(refusal)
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

    def _take_commands(self) -> None:
        """Between two ticks: every stop, then a few queued commands."""
        self._urgent.run_pending()
        self._controls.run_pending(PER_ROUND)

    def _ask_batteries(self) -> None:
        mission = self.mission
        now = time.perf_counter()
        if mission is not None and now - self._batteries_asked_s >= self.options.battery_every_s:
            self._batteries_asked_s = now
            for rid in mission.ids:
                mission.commands.battery(rid)

    # --------------------------------------------------------------- missions
    def _open(self, config: ArenaConfig) -> None:
        from arena.console.archive import ConsoleRun
        from run.folders import new_run_folder
        from run.opening import open_run
        from run.spec import OutputSpec, RunSpec

        self.error = ""
        self.config = config
        options = self.options
        # The operator's plans run in the mission's planning process (plan_later), so the fleet
        # planner's own pool of workers would stand idle.
        spec = RunSpec(
            config=config,
            profile=options.profile,
            backend=options.backend,
            backend_options=options.backend_options,
            seed=options.backend_options.seed,
            planner_workers=1,
            controller=options.controller,
            safety=options.safety,
            output=OutputSpec(
                folder=new_run_folder(options.out_root, f"console-{config.scenario.name}"),
                name=f"console {config.scenario.name}",
                plots=False,  # drawn by the console's results worker as robots finish
            ),
        )
        try:
            opened = open_run(spec)
        except BackendUnavailable as exc:
            self.error = str(exc)
            log.warning("console: %s", exc)
            self.publish(self._hello())
            return
        backend, mission = opened.backend, opened.mission
        self.backend, self.mission = backend, mission
        self.run = ConsoleRun(opened, self._plotted)
        bus = mission.bus
        bus.subscribe(self._on_tick, Ticked)
        bus.subscribe(self._on_route, RoutePlanned)
        bus.subscribe(self._on_hold, HoldChanged)
        bus.subscribe(self._on_crossings, CrossingsFound)
        bus.subscribe(self._on_finished, RobotFinished)
        bus.subscribe(self._on_lost, DeviceLost)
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
        loop.between_ticks += [self._take_commands, self._ask_batteries]
        loop.after_tick.append(self._send_state)
        loop.while_paused.append(lambda: self._send_state(idle=True))
        self._loop = loop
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
        if run is not None:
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

    # ------------------------------------------------------------ listeners
    def _on_tick(self, event: Ticked) -> None:
        if event.frame is not None:
            self._last_frame = event.frame

    def on_progress(self, robot_id: int, progress: SearchProgress) -> None:
        """The tree as it grows, at most :data:`TREE_EVERY_S` apart (the route's message
        carries the final one)."""
        now = time.perf_counter()
        if now - self._tree_sent_s < TREE_EVERY_S:
            return
        self._tree_sent_s = now
        self.publish(Tree.of(robot_id, progress).json_dict())

    def _on_route(self, event: RoutePlanned) -> None:
        self.publish(Route.of(event.robot_id, event.result, event.route_m, event.replanned).json_dict())

    def _on_hold(self, event: HoldChanged) -> None:
        self.publish(Hold(t_s=round(event.t_s, 3), **event.hold.as_json()).json_dict())

    def _on_lost(self, event: DeviceLost) -> None:
        """The page is told at once (the loop stops the robots: :class:`MissionLoop`)."""
        self.publish(Lost(**event.as_json()).json_dict())

    def _on_crossings(self, event: CrossingsFound) -> None:
        self.publish(Crossings(crossings=[c.as_json() for c in event.crossings]).json_dict())

    def _on_finished(self, event: RobotFinished) -> None:
        self.publish(Finished(robot=event.robot_id, reached=event.reached, reason=event.reason).json_dict())

    def _plotted(self, robot_id: int, rows: int) -> None:
        self.publish(Plot(robot=robot_id, url=f"/plots/{robot_id}.png?v={rows}").json_dict())

    # --------------------------------------------------------------- state
    def _state(self) -> State:
        mission = self.mission
        return State.of(
            None if mission is None else mission.view(),
            None if mission is None else mission.config.robot.battery,
            paused=self.pacing.paused,
            speed=self.pacing.speed,
            error=self.error,
        )

    def _send_state(self, idle: bool = False) -> None:
        if self.watchers == 0:  # nobody to tell: no state built, no frame encoded
            return
        now = time.perf_counter()
        period = 1.0 / (2.0 if idle else self.options.frame_hz)
        if now - self._last_sent_s < 0.9 * period:  # ticks come on a grid: do not miss one by jitter
            return
        self._last_sent_s = now
        state = self._state()
        frame = self._last_frame
        if frame is not None and not idle:
            self._frames.offer(frame.image, state)
            self._last_frame = None
        else:
            self.publish(state.json_dict())

    def _hello(self) -> dict[str, Any]:
        from stack.config import SCENARIO_DIR
        from stack.planning.registry import PLANNERS

        config, mission = self.config, self.mission
        hello = Hello(
            backend=self.options.backend,
            scenario=config.scenario.name if config is not None else self._scenario,
            scenarios=sorted(
                {p.stem for p in SCENARIO_DIR.glob("*.toml")}
                | ({config.scenario.name} if config is not None else set())
            ),
            planners=list(PLANNERS.names()),
            error=self.error,
            paused=self.pacing.paused,
            speed=self.pacing.speed,
            lab=self.lab,
        )
        if config is not None:
            hello.describe_table(config, mission, self.options.frame_width_px)
        if mission is not None:
            hello.describe_mission(mission, [rid for rid in mission.ids if self.plot_path(rid) is not None])
        return hello.json_dict()
