"""The twin as a backend: camera, radio and clock in lockstep with its physics.

Reading the camera waits, in simulated time, for the next frame as reading a
real camera waits for the next exposure; sleeping on the clock steps the
physics. The stack sees only frames and radio reports; ground truth is
offered by :meth:`TwinBackend.truth` to callers that ask for it by name
(state-feedback experiments, tests that score perception).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from stack.config.schema import ArenaConfig, Obstacle
from stack.messages import Frame
from stack.runtime.backend import Backend, BackendOptions, BackendUnavailable
from twin.camera_model import CameraModel
from twin.deliveries import Delivery, DeliverySchedule
from twin.events import EventQueue
from twin.faults import EpisodeFaults
from twin.physics import TwinWorld
from twin.radio import SimulatedRadio
from twin.renderer import SyntheticCamera
from twin.settings import FaultConfig, twin_settings


class TwinBackend:
    def __init__(self, config: ArenaConfig, seed: int = 0) -> None:
        ids = [r.id for r in config.scenario.robots]
        faults = twin_settings(config).faults
        self.faults = EpisodeFaults(faults, ids, seed) if faults != FaultConfig() else None
        """This episode's injected faults (``[backend.twin.faults]``), None when it has none."""
        if self.faults is not None:
            config = self.faults.apply(config)
        self.config = config
        root = np.random.SeedSequence(seed)
        # a third child leaves the first two as they were
        camera_seed, radio_seed, fleet_seed = root.spawn(3)
        self.world = TwinWorld(config, rng=np.random.default_rng(fleet_seed))
        self.events = EventQueue()
        self.radio = SimulatedRadio(
            config.radio,
            self.world,
            self.events,
            np.random.default_rng(radio_seed),
            extra_latency_s=None if self.faults is None else self.faults.extra_latency_s,
        )
        if self.faults is not None:
            self.world.sag_batteries(self.faults.battery_sag)
        self.camera = TwinCamera(self, np.random.default_rng(camera_seed))
        self.clock = TwinClock(self)

    def advance_to(self, t_s: float) -> None:
        """Step the physics up to ``t_s``, firing radio events on the step they fall in."""
        world = self.world
        while True:
            self.events.run_due(world.time_s)
            target = min(t_s, self.events.next_time())
            steps = math.ceil((target - world.time_s) / world.step_s - 1e-9)
            if steps <= 0:
                if target >= t_s:
                    return
                steps = 1
            world.step(steps)

    @functools.cached_property
    def truth_feed(self) -> TwinTruthFeed:
        """The true poses on the camera's timing chain, from the first exposure after it is
        first asked for (:meth:`as_backend` asks; a bare twin that only renders never does)."""
        return TwinTruthFeed(self)

    def truth(self) -> np.ndarray:
        """Ground-truth poses (N, 3) [m, m, rad], in the order of ``world.ids``."""
        return self.world.poses()

    def add_obstacle(self, obstacle: Obstacle) -> None:
        """Lay an obstacle on the table: the physics has it at once, and so has the camera
        (its static scene is drawn anew); the stack maps it at its next survey."""
        self.world.add_obstacle(obstacle)
        self.config = self.world.config
        old = self.camera.renderer
        self.camera.renderer = SyntheticCamera(self.config, [int(i) for i in self.world.ids], old.rng)
        self.camera.renderer.hidden = old.hidden

    def stop_robots(self) -> None:
        """Closing the twin stops its robots, as closing the real radio does."""
        self.radio.stop_all()

    def contacts(self) -> list[dict]:
        """Every contact so far (ground truth), as plain records."""
        return [c.as_dict() for c in self.world.contacts.contacts]

    def as_backend(self) -> Backend:
        return Backend(
            name="twin",
            camera=self.camera,
            radio=self.radio,
            clock=self.clock,
            truth=self.truth,
            truth_feed=self.truth_feed,
            contacts=self.contacts,
            add_obstacle=self.add_obstacle,
            simulated_clock=True,
            engine=self,
            closers=[self.stop_robots],
        )


@dataclass(frozen=True, slots=True)
class _Exposure:
    poses: np.ndarray
    velocities: np.ndarray
    dropped: bool


class TwinCamera:
    """Implements :class:`stack.runtime.backend.Camera`: frames of what each exposure saw,
    delivered on the timing chain of ``config.timing``."""

    def __init__(self, backend: TwinBackend, rng: np.random.Generator) -> None:
        self._backend = backend
        self._rng = rng
        config = backend.config
        self.period_s = 1.0 / config.camera.fps
        self.renderer = SyntheticCamera(config, [int(i) for i in backend.world.ids], rng)
        self.dropped = 0
        self._schedule = DeliverySchedule(config, backend.events, self._expose)

    def _expose(self) -> _Exposure:
        world, faults = self._backend.world, self._backend.faults
        dropped = bool(self._rng.random() < self.renderer.effects.drop_prob)
        if faults is not None:
            dropped = faults.drops(world.time_s) or dropped
        self.dropped += dropped
        return _Exposure(world.poses(), world.velocities(), dropped)

    def read(self) -> Frame | None:
        """The newest frame delivered and not read yet, waiting (in simulated time) for the
        next one when there is none; None when the camera dropped it."""
        return self._frame(_wait(self._backend, self._schedule))

    def poll(self) -> Frame | None:
        """The newest frame delivered by now and not read yet, without waiting."""
        due = self._schedule.newest_due(self._backend.world.time_s)
        return None if due is None else self._frame(due)

    def _frame(self, delivery: Delivery[_Exposure]) -> Frame | None:
        shot = delivery.payload
        if shot.dropped:
            return None
        faults = self._backend.faults
        hide = () if faults is None else faults.hidden(delivery.exposure_s)
        image = self.renderer.render(shot.poses, shot.velocities, hide=hide)
        return Frame(image=image, t_s=delivery.exposure_s, index=delivery.frame_index)


class TwinTruthFeed:
    """Implements :class:`stack.runtime.backend.PoseFeed`: the true poses of each exposure, on
    the camera's timing chain (state-feedback runs see what the camera would, as late)."""

    def __init__(self, backend: TwinBackend) -> None:
        self._backend = backend
        world = backend.world
        self._schedule = DeliverySchedule(backend.config, backend.events, world.poses, world.time_s)

    def read(self) -> tuple[float, np.ndarray]:
        due = _wait(self._backend, self._schedule)
        return due.exposure_s, due.payload

    def poll(self) -> tuple[float, np.ndarray] | None:
        due = self._schedule.newest_due(self._backend.world.time_s)
        return None if due is None else (due.exposure_s, due.payload)


def _wait(backend: TwinBackend, schedule: DeliverySchedule[Any]) -> Delivery[Any]:
    due = schedule.newest_due(backend.world.time_s)
    if due is None:
        backend.advance_to(schedule.next_delivery_s(backend.world.time_s))
        due = schedule.newest_due(backend.world.time_s)
    assert due is not None, "the physics reached the delivery's time"
    return due


class TwinClock:
    """Implements :class:`stack.runtime.backend.Clock` in simulated time."""

    def __init__(self, backend: TwinBackend) -> None:
        self._backend = backend

    def now(self) -> float:
        return self._backend.world.time_s

    def sleep_until(self, t_s: float) -> None:
        self._backend.advance_to(t_s)


def open_twin(config: ArenaConfig, options: BackendOptions) -> Backend:
    """The twin as a :class:`~stack.runtime.backend.Backend`, with its truth and contacts.
    A camera that would not see the whole table is refused, saying why."""
    problem = table_out_of_view(config)
    if problem:
        raise BackendUnavailable(problem)
    return TwinBackend(config, seed=options.seed).as_backend()


def table_out_of_view(config: ArenaConfig) -> str:
    """Why the twin's camera would not see the whole table ("" when it does): a measured lens
    laid over a scenario (a profile of ``arena calibrate camera``) also needs the camera's
    height, which a lens calibration cannot see."""
    camera = config.camera
    w, h = config.table.width_m, config.table.height_m
    corners = CameraModel(camera).project(np.array([[0.0, 0.0], [w, 0.0], [w, h], [0.0, h]]))
    outside = [
        (c, p)
        for c, p in zip(("lower-left", "lower-right", "upper-right", "upper-left"), corners, strict=True)
        if not (0 <= p[0] < camera.width_px and 0 <= p[1] < camera.height_px)
    ]
    if not outside:
        return ""
    name, (u, v) = outside[0]
    fx, _ = camera.focal_px()
    return (
        f"the twin's camera does not see the whole table: its {name} corner falls at pixel "
        f"({u:.0f}, {v:.0f}), outside the {camera.width_px} x {camera.height_px} frame "
        f"(fx {fx:.0f} px at camera.height_m {camera.height_m} m: raise camera.height_m)"
    )
