"""The console's mission: the loop in its own thread, and what a browser sees of it.

One thread owns the mission. It runs the queued commands between ticks (the
operator's, through the command surface, and the twin's own: pause, speed,
reset, scenario, a box laid on the table), ticks, paces the twin to
``speed`` times real time, and turns the mission's events into messages.
Frames are JPEG-encoded on a second thread, only while a browser watches, at
``frame_hz``: the loop never waits for a browser.

Messages go out through ``publish(message)``: a dict (sent as JSON) or bytes
(a JPEG frame, announced by the state message before it). On every way out
of the loop every robot is sent a stop.
"""

from __future__ import annotations

import base64
import io
import logging
import math
import threading
import time
import zipfile
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from stack.config.schema import ArenaConfig, PlannerConfig, RectObstacle
from stack.messages import Frame
from stack.planning.search import SearchProgress
from stack.runtime.backend import Backend, BackendOptions, BackendUnavailable
from stack.runtime.call_queue import CallQueue
from stack.runtime.events import (
    CrossingsFound,
    DeviceLost,
    HoldChanged,
    RobotFinished,
    RoutePlanned,
    Ticked,
)
from stack.runtime.fleet import CommandRefused
from stack.runtime.mission import Mission

if TYPE_CHECKING:
    from arena.recording import RecordingListener, RunRecording
    from arena.results import PositionLog

log = logging.getLogger(__name__)

Publish = Callable[[dict[str, Any] | bytes], None]


@dataclass(frozen=True, kw_only=True)
class ConsoleOptions:
    scenario: str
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


def _forward(source: Future, target: Future, reply: Callable[[Any], Any] = lambda result: result) -> None:
    """Once ``source`` ends, ``target`` gets ``reply(result)``, or the exception."""

    def done(finished: Future) -> None:
        error = finished.exception()
        if error is not None:
            target.set_exception(error)
        else:
            target.set_result(reply(finished.result()))

    source.add_done_callback(done)


def _then(future: Future, reply: Callable[[Any], dict[str, Any]]) -> Future:
    """A future of ``reply(result)`` once ``future`` has its result (or its refusal)."""
    replied: Future = Future()
    _forward(future, replied, reply)
    return replied


TREE_EVERY_S = 0.5
"""Shortest wall time between two trees sent to the pages while a plan grows one."""


def _packed_tree(nodes: np.ndarray, parents: np.ndarray) -> dict[str, Any]:
    """A tree for the page: its nodes as little-endian float32 (x, y) pairs and its parents as
    int32, each base64 in the JSON. 20,000 nodes as JSON numbers were a megabyte to format in
    the console's process and to parse in the page, four times a second: enough to hold up
    the radio's frames past the firmware's watchdog, which stopped a robot driven by hand."""
    count = len(parents)
    return {
        "count": count,
        "nodes": base64.b64encode(np.asarray(nodes[:count], dtype="<f4").tobytes()).decode("ascii"),
        "parents": base64.b64encode(np.asarray(parents[:count], dtype="<i4").tobytes()).decode("ascii"),
    }


def _age(now_s: float, then_s: float) -> float | None:
    """Seconds since ``then_s``, or None before the first (JSON has no infinity)."""
    return round(now_s - then_s, 3) if math.isfinite(then_s) else None


def _round(points: Any, digits: int = 4) -> list:
    return np.round(np.asarray(points, dtype=float), digits).tolist()


class ConsoleSession:
    def __init__(self, options: ConsoleOptions, publish: Publish) -> None:
        self.options = options
        self.publish = publish
        self.watchers = 0
        """Browsers connected (frames are encoded only while there is one)."""
        self.speed = options.speed
        self.paused = False
        self.error = ""
        """Why there is no mission (a survey that failed), or ""."""
        self.mission: Mission | None = None
        self.backend: Backend | None = None
        self.config: ArenaConfig | None = None
        self.out: Path | None = None
        self._scenario = options.scenario
        self._controls = CallQueue()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="console-loop", daemon=True)
        self._frame_slot: tuple[np.ndarray, dict] | None = None
        self._frame_ready = threading.Event()
        self._encoder = threading.Thread(target=self._encode_loop, name="console-jpeg", daemon=True)
        self._plots = ThreadPoolExecutor(max_workers=1, thread_name_prefix="console-plots")
        self._last_frame: Frame | None = None
        self._recording: RunRecording | None = None
        self._listener: RecordingListener | None = None
        self._positions: PositionLog | None = None
        self._opened_wall = 0.0
        self._batteries_asked_s = -math.inf
        self._last_sent_s = -math.inf
        self._pace_origin: tuple[float, float] | None = None
        self._frames_sent = 0
        self._tree_sent_s = -math.inf
        self.ready = threading.Event()
        """Set once the first mission is up (or failed to come up)."""

    # ------------------------------------------------------------ lifecycle
    def start(self) -> None:
        self._thread.start()
        self._encoder.start()

    def close(self, timeout_s: float = 10.0) -> None:
        """Stop the loop (every robot gets a stop) and the helper threads."""
        self._stop.set()
        self._frame_ready.set()
        if self._thread.is_alive():
            self._thread.join(timeout_s)
        self._encoder.join(timeout_s)
        self._plots.shutdown(wait=True)

    # ------------------------------------------------------- from the web side
    def submit(self, message: Any) -> Future:
        """Queue a validated client message for the loop thread; the future holds the reply's
        result (a dict) or the refusal. A plan's reply comes when the plan is installed, while
        the loop goes on ticking."""
        reply: Future = Future()

        def answered(queued: Future) -> None:
            error = queued.exception()
            if error is not None:
                reply.set_exception(error)
            elif isinstance(queued.result(), Future):  # a plan: answered once it is installed
                _forward(queued.result(), reply)
            else:
                reply.set_result(queued.result())

        self._controls.put(lambda: self._handle(message)).add_done_callback(answered)
        return reply

    def hello(self) -> Future:
        """The full picture a newly connected browser needs, built on the loop thread."""
        return self._controls.put(self._hello)

    def download(self) -> Future:
        """The run folder as a zip archive (results written first), built on the loop thread."""
        return self._controls.put(self._archive)

    def plot_path(self, robot_id: int) -> Path | None:
        if self.out is None:
            return None
        path = self.out / f"robot_{robot_id}.png"
        return path if path.is_file() else None

    # ------------------------------------------------------------------ loop
    def _loop(self) -> None:
        try:
            self._open(self._scenario)
            self.ready.set()
            while not self._stop.is_set():
                self._controls.run_pending()
                mission = self.mission
                if mission is None or self.paused:
                    self._send_state(idle=True)
                    self._stop.wait(0.02)
                    continue
                mission.commands.run_pending()
                self._ask_batteries(mission)
                mission.tick()
                self._pace()
                self._send_state()
        except Exception as exc:
            log.exception("the console's loop stopped")
            self.error = f"the loop stopped: {exc}"
            self.publish({"type": "error", "message": self.error})
        finally:
            self.ready.set()
            self._shut()
            self._controls.fail_pending(CommandRefused("the console is shutting down"))

    def _ask_batteries(self, mission: Mission) -> None:
        now = time.perf_counter()
        if now - self._batteries_asked_s >= self.options.battery_every_s:
            self._batteries_asked_s = now
            for rid in mission.ids:
                mission.commands.battery(rid)

    def _pace(self) -> None:
        """Twin: hold the loop to ``speed`` simulated seconds per wall second."""
        if self.speed is None or self.mission is None or self.options.backend != "twin":
            return
        now_sim, now_wall = self.mission.clock.now(), time.perf_counter()
        if self._pace_origin is None:
            self._pace_origin = (now_sim, now_wall)
            return
        sim0, wall0 = self._pace_origin
        ahead = wall0 + (now_sim - sim0) / self.speed - now_wall
        if ahead > 0:
            self._stop.wait(ahead)
        elif ahead < -0.5:  # far behind (a long plan): start pacing anew, do not race
            self._pace_origin = (now_sim, now_wall)

    # --------------------------------------------------------------- missions
    def _open(self, scenario: str) -> None:
        from arena.backends import open_backend
        from arena.recording import RecordingListener, RunRecording
        from arena.results import PositionLog
        from arena.run_folders import new_run_folder
        from stack.config import load_config

        self._shut()
        self.error = ""
        config = load_config(scenario)
        self.config = config
        self._scenario = scenario
        try:
            backend = open_backend(self.options.backend, config, self.options.backend_options)
        except BackendUnavailable as exc:
            self.error = str(exc)
            log.warning("console: %s", exc)
            self.publish(self._hello())
            return
        self.backend = backend
        # The operator's plans run in the mission's planning process (plan_later), so the fleet
        # planner's own pool of workers would stand idle.
        mission = Mission(
            config, backend, feedback="camera", seed=self.options.backend_options.seed, planner_workers=1
        )
        self.mission = mission
        self.out = new_run_folder(self.options.out_root, f"console-{config.scenario.name}")
        self._positions = PositionLog(truth=backend.truth)
        self._recording = RunRecording(
            self.out / "recording.rrd", config, name=f"console {config.scenario.name}"
        )
        self._listener = RecordingListener(self._recording, mission.ids, truth=backend.truth)
        self._listener.subscribe(mission.bus)
        bus = mission.bus
        bus.subscribe(self._positions.on_tick, Ticked)
        bus.subscribe(self._on_tick, Ticked)
        bus.subscribe(self._on_route, RoutePlanned)
        bus.subscribe(self._on_hold, HoldChanged)
        bus.subscribe(self._on_crossings, CrossingsFound)
        bus.subscribe(self._on_finished, RobotFinished)
        bus.subscribe(self._on_lost, DeviceLost)
        self._pace_origin = None
        self._opened_wall = time.perf_counter()
        self.paused = False
        try:
            mission.survey()
            mission.started_s = mission.clock.now()
            mission.commands.jobs.prestart()
            mission.settle_heap()
        except Exception as exc:
            self.error = str(exc)
            log.warning("console: %s", exc)
            self._shut()
        self.publish(self._hello())

    def _shut(self) -> None:
        """Stop every robot and close the current mission, its recording and its backend."""
        mission, backend = self.mission, self.backend
        self.mission = None
        self.backend = None
        if mission is not None:
            try:
                mission.commands.stop_all()
                mission.safety.end(mission.clock.now())
            finally:
                mission.close()
        if backend is not None:
            backend.close()
        if self._listener is not None:
            self._listener.close()
            self._listener = None
        if self._recording is not None:
            self._recording.close()
            self._recording = None

    # ------------------------------------------------------------- commands
    def _handle(self, message: Any) -> dict[str, Any] | Future:
        kind = message.type
        if kind in ("pause", "resume", "reset", "speed", "scenario", "add_box"):
            return self._twin_control(message)
        if kind == "reconnect":
            return self._reconnect()
        if kind == "survey":
            return self._survey()
        mission = self._need_mission()
        commands = mission.commands
        if kind == "plan":
            robot = message.robot

            def watch(progress: SearchProgress) -> None:
                self._on_progress(robot, progress)

            planned = commands.plan_later(
                robot,
                message.goal,
                start_m=message.start,
                params=self._planner_params(message),
                progress=watch,
            )
            return _then(
                planned,
                lambda result: {
                    "solved": result.solved,
                    "cost_m": round(result.cost, 4),
                    "time_s": round(result.time_s, 4),
                    "goal_distance_m": round(result.goal_distance_m, 4),
                    "iterations": result.iterations,
                    "nodes": result.nodes,
                },
            )
        if kind == "plan_all":
            return _then(
                commands.plan_all_later(),
                lambda plan: {
                    "planned": sorted(plan.results),
                    "failed": {str(k): v for k, v in plan.errors.items()},
                    "crossings": [c.as_json() for c in plan.crossings],
                },
            )
        if kind == "start_all":
            return {"started": commands.start_all()}
        if kind == "stop_all":
            commands.stop_all()
            return {}
        if kind == "drive":
            commands.drive(message.robot, message.v_m_s, message.w_rad_s)
            return {}
        getattr(commands, kind)(message.robot)  # start, stop, override, battery, cancel_plan
        return {}

    def _need_mission(self) -> Mission:
        if self.mission is None:
            raise CommandRefused(f"no mission: {self.error or 'the console is starting'}")
        return self.mission

    def _planner_params(self, message: Any) -> PlannerConfig:
        assert self.config is not None
        wanted = {
            "planner": message.planner,
            "nodes": message.nodes,
            "epsilon_m": message.epsilon_m,
            "radius_m": message.radius_m,
            "time_limit_s": message.time_limit_s,
        }
        tree = self.config.planner.model_dump() | {k: v for k, v in wanted.items() if v is not None}
        try:
            return PlannerConfig.model_validate(tree)
        except ValueError as exc:
            raise CommandRefused(f"planner settings: {exc.errors()[0]['msg']}") from None  # type: ignore[attr-defined]

    def _twin_control(self, message: Any) -> dict[str, Any]:
        kind = message.type
        if self.options.backend != "twin":
            raise CommandRefused(f"{kind}: a control of the twin's; this console drives the real table")
        if kind == "pause":
            self.paused = True
            if self.mission is not None:
                self.mission.commands.stop_all()
        elif kind == "resume":
            self.paused = False
            self._pace_origin = None
        elif kind == "speed":
            self.speed = None if message.speed == "max" else float(message.speed)
            self._pace_origin = None
        elif kind == "reset":
            self._open(self._scenario)
        elif kind == "scenario":
            from stack.config import ConfigError

            try:
                self._open(message.name)
            except ConfigError as exc:
                raise CommandRefused(str(exc)) from None
        elif kind == "add_box":
            self._add_box(message)
        return {"paused": self.paused, "speed": self.speed}

    def _add_box(self, message: Any) -> None:
        assert self.config is not None
        mission = self._need_mission()
        box = RectObstacle(
            kind="rect", center_m=message.center_m, size_m=message.size_m, angle_deg=message.angle_deg
        )
        from stack.geometry import obstacle_outline, signed_distance_to_polygon

        outline = obstacle_outline(box)
        w, h = self.config.table.width_m, self.config.table.height_m
        if (
            outline[:, 0].min() < 0
            or outline[:, 1].min() < 0
            or outline[:, 0].max() > w
            or outline[:, 1].max() > h
        ):
            raise CommandRefused("the box must lie on the table")
        reach = self.config.robot.body_size_m * math.sqrt(0.5)
        truth = (
            self.backend.truth() if self.backend is not None and self.backend.truth else mission.poses.poses
        )
        for rid, pose in zip(mission.ids, truth, strict=True):
            if signed_distance_to_polygon(pose[:2], outline) < reach:
                raise CommandRefused(f"the box would land on robot {rid}")
        assert self.backend is not None and self.backend.add_obstacle is not None
        self.backend.add_obstacle(box)

    def _reconnect(self) -> dict[str, Any]:
        """Open the devices again after one was lost (a new mission, robots stopped)."""
        if self.mission is not None and self.mission.lost is None:
            raise CommandRefused("nothing is lost: the devices are open")
        self._open(self._scenario)
        if self.mission is None:
            raise CommandRefused(f"reconnect: {self.error}")
        return {"reconnected": True}

    def _survey(self) -> dict[str, Any]:
        mission = self._need_mission()
        if mission.fleet.running().any():
            raise CommandRefused("stop every robot before surveying the table again")
        mission.survey()
        self.publish(self._hello())
        return {"obstacles": len(mission.routes.obstacles)}

    # ------------------------------------------------------------ listeners
    def _on_tick(self, event: Ticked) -> None:
        if event.frame is not None:
            self._last_frame = event.frame

    def _on_progress(self, robot_id: int, progress: SearchProgress) -> None:
        """The tree as it grows, at most :data:`TREE_EVERY_S` apart (the route's message
        carries the final one)."""
        now = time.perf_counter()
        if now - self._tree_sent_s < TREE_EVERY_S:
            return
        self._tree_sent_s = now
        self.publish(
            {
                "type": "tree",
                "robot": robot_id,
                **_packed_tree(progress.tree_nodes, progress.tree_parents),
                "max": progress.max_nodes,
                "solved": progress.solved,
            }
        )

    def _on_route(self, event: RoutePlanned) -> None:
        self.publish(_route_message(event.robot_id, event.result, event.route_m, event.replanned))

    def _on_hold(self, event: HoldChanged) -> None:
        self.publish({"type": "hold", "t_s": round(event.t_s, 3), **event.hold.as_json()})

    def _on_lost(self, event: DeviceLost) -> None:
        """Every robot stops where it is (routed robots stay routed, to start again once the
        devices are back), confirmed where the radio still can; the page is told at once."""
        self.publish({"type": "lost", **event.as_json()})
        mission = self.mission
        if mission is not None:
            mission.commands.stop_all()
            if event.what != "coordinator":
                mission.stop_robots()

    def _on_crossings(self, event: CrossingsFound) -> None:
        self.publish({"type": "crossings", "crossings": [c.as_json() for c in event.crossings]})

    def _on_finished(self, event: RobotFinished) -> None:
        mission = self.mission
        if mission is None or self.out is None:
            return
        self.publish(
            {"type": "finished", "robot": event.robot_id, "reached": event.reached, "reason": event.reason}
        )
        if event.reached:
            rows = list(mission.records.rows(event.robot_id))
            self._plots.submit(self._plot, event.robot_id, rows, self.out)

    def _plot(self, robot_id: int, rows: list, out: Path) -> None:
        from arena.plot_data import draw_robot, robot_series
        from stack.runtime.records import RunRecords

        records = RunRecords()
        for row in rows:
            records.add(robot_id, row)
        draw_robot(out / f"robot_{robot_id}.png", robot_id, robot_series(records, robot_id))
        self.publish({"type": "plot", "robot": robot_id, "url": f"/plots/{robot_id}.png?v={len(rows)}"})

    # --------------------------------------------------------------- state
    def _state(self) -> dict[str, Any]:
        mission = self.mission
        state: dict[str, Any] = {
            "type": "state",
            "paused": self.paused,
            "speed": self.speed,
            "error": self.error,
            "wall_ms": time.time() * 1e3,
        }
        if mission is None:
            return state
        assert self.config is not None
        holds = mission.safety.open
        battery = self.config.robot.battery
        stats = mission.radio.delivery_rates()
        robots = []
        for k, rid in enumerate(mission.ids):
            slot = mission.fleet.slots[rid]
            hold = holds.get(rid)
            rows = mission.records.rows(rid)
            last = rows[-1] if rows else None
            reading = mission.batteries.get(rid)
            robots.append(
                {
                    "id": rid,
                    "state": mission.fleet.shown(rid, holds),
                    "reason": slot.reason,
                    "hold": hold.reason.name.lower() if hold else "",
                    "hold_text": hold.reason.value if hold else "",
                    "hold_by": list(hold.by) if hold else [],
                    "pose": _round(mission.poses.poses[k], 4),
                    "seen": bool(mission.clock.now() - mission.poses.last_seen_s[k] <= 0.5),
                    "v_m_s": round(last.v_m_s, 4) if last else 0.0,
                    "w_rad_s": round(last.w_rad_s, 3) if last else 0.0,
                    "goal": None if slot.goal_m is None else _round(slot.goal_m, 4),
                    "battery_v": None if reading is None else round(reading.volts, 3),
                    "battery_pct": None
                    if reading is None
                    else round(reading.percent(battery.empty_v, battery.full_v)),
                    "delivery": stats.get(rid),
                    "replans": slot.replans,
                }
            )
        now = mission.clock.now()
        state.update(
            t_s=round(now - mission.started_s, 3),
            robots=robots,
            lost=None if mission.lost is None else mission.lost.as_json(),
            frame_age_s=_age(now, mission.poses.last_frame_s),
        )
        return state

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
            self._frame_slot = (frame.image, state)
            self._last_frame = None
            self._frame_ready.set()
        else:
            self.publish(state)

    def _encode_loop(self) -> None:
        import cv2

        while not self._stop.is_set():
            self._frame_ready.wait()
            self._frame_ready.clear()
            slot, self._frame_slot = self._frame_slot, None
            if slot is None:
                continue
            image, state = slot
            h, w = image.shape[:2]
            width = min(self.options.frame_width_px, w)
            small = cv2.resize(image, (width, round(h * width / w)), interpolation=cv2.INTER_AREA)
            ok, jpeg = cv2.imencode(".jpg", small, [cv2.IMWRITE_JPEG_QUALITY, self.options.jpeg_quality])
            if not ok:
                continue
            self._frames_sent += 1
            state["frame"] = self._frames_sent
            state["wall_ms"] = time.time() * 1e3
            self.publish(state)
            self.publish(jpeg.tobytes())

    def _hello(self) -> dict[str, Any]:
        """Everything a page draws that changes seldom: table, homography, map, routes."""
        from stack.config import SCENARIO_DIR
        from stack.perception.annotate import guard_band_edges
        from stack.planning.registry import PLANNERS

        hello: dict[str, Any] = {
            "type": "hello",
            "backend": self.options.backend,
            "scenario": self.config.scenario.name if self.config is not None else self._scenario,
            "scenarios": sorted(
                {p.stem for p in SCENARIO_DIR.glob("*.toml")}
                | ({self.config.scenario.name} if self.config is not None else set())
            ),
            "planners": list(PLANNERS.names()),
            "error": self.error,
            "paused": self.paused,
            "speed": self.speed,
        }
        config, mission = self.config, self.mission
        if config is None:
            return hello
        inverse = mission.perception.calibration.table_to_pixels if mission is not None else None
        hello.update(
            table_m=[config.table.width_m, config.table.height_m],
            image_px=[config.camera.width_px, config.camera.height_px],
            frame_width_px=min(self.options.frame_width_px, config.camera.width_px),
            table_to_pixel=None if inverse is None else np.asarray(inverse).tolist(),
            circles={
                "radius_m": config.safety.circle_radius_m,
                "front_m": config.safety.front_offset_m,
                "rear_m": config.safety.rear_offset_m,
            },
            robot_size_m=config.robot.body_size_m,
            planner=config.planner.model_dump(),
            drive={"max_v_m_s": round(mission.commands.max_speed_m_s, 4) if mission else 0.25},
            manual_timeout_s=config.safety.manual_timeout_s,
        )
        if mission is None:
            return hello
        occupancy = mission.routes.occupancy
        hello.update(
            robots=mission.ids,
            obstacles=[_round(o) for o in mission.routes.obstacles],
            guard_band=[_round(e) for e in guard_band_edges(occupancy)] if occupancy is not None else [],
            routes=[
                _route_message(rid, slot.plan, slot.progress.route, slot.replans > 0)
                for rid, slot in mission.fleet.slots.items()
                if slot.plan is not None and slot.progress is not None
            ],
            tracks={
                str(rid): _round([[r.x_m, r.y_m] for r in mission.records.rows(rid)[::10]], 4)
                for rid in mission.ids
            },
            crossings=[c.as_json() for c in mission.routes.crossings],
            plots=[rid for rid in mission.ids if self.plot_path(rid) is not None],
        )
        return hello

    def _archive(self) -> bytes:
        from arena.results import summarise, write_results

        mission = self._need_mission()
        assert self.config is not None and self.out is not None
        report = mission.report(
            mission.clock.now() - mission.started_s, time.perf_counter() - self._opened_wall
        )
        assert self._positions is not None
        summary = summarise(
            self.config, mission, report, self._positions, seed=self.options.backend_options.seed
        )
        write_results(self.out, self.config, mission, summary)
        if self._listener is not None and self._recording is not None:
            self._listener.flush()
            self._recording.flush()
        buffer = io.BytesIO()
        with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as archive:
            for path in sorted(self.out.iterdir()):
                archive.write(path, f"{self.out.name}/{path.name}")
        return buffer.getvalue()


def _route_message(robot_id: int, result: Any, route_m: np.ndarray, replanned: bool) -> dict[str, Any]:
    return {
        "type": "route",
        "robot": robot_id,
        "route": _round(result.route),
        "waypoints": len(route_m),
        "tree": _packed_tree(result.tree_nodes, result.tree_parents),
        "solved": result.solved,
        "cost_m": round(result.cost, 4),
        "time_s": round(result.time_s, 4),
        "goal_distance_m": round(result.goal_distance_m, 4),
        "replanned": replanned,
    }
