"""The twin as a backend: camera, radio and clock in lockstep with its physics.

Reading the camera waits, in simulated time, for the next frame as reading a
real camera waits for the next exposure; sleeping on the clock steps the
physics. The stack sees only frames and radio reports; ground truth is
offered by :meth:`TwinBackend.truth` to callers that ask for it by name
(state-feedback experiments, tests that score perception).
"""

from __future__ import annotations

import math

import numpy as np

from stack.config.schema import ArenaConfig, Obstacle
from stack.runtime.backend import Backend, BackendOptions
from stack.runtime.messages import Frame
from twin.events import EventQueue
from twin.physics import TwinWorld
from twin.radio import SimulatedRadio
from twin.renderer import SyntheticCamera


class TwinBackend:
    def __init__(self, config: ArenaConfig, seed: int = 0) -> None:
        self.config = config
        root = np.random.SeedSequence(seed)
        camera_seed, radio_seed = root.spawn(2)
        self.world = TwinWorld(config)
        self.events = EventQueue()
        self.radio = SimulatedRadio(config.radio, self.world, self.events, np.random.default_rng(radio_seed))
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
            contacts=self.contacts,
            add_obstacle=self.add_obstacle,
            closers=[self.radio.stop_all],
        )


class TwinCamera:
    """Implements :class:`stack.runtime.backend.Camera`: frames at the configured rate."""

    def __init__(self, backend: TwinBackend, rng: np.random.Generator) -> None:
        self._backend = backend
        self._rng = rng
        config = backend.config
        self.period_s = 1.0 / config.camera.fps
        self.renderer = SyntheticCamera(config, [int(i) for i in backend.world.ids], rng)
        self._next_index = 0
        self.dropped = 0

    def read(self) -> Frame | None:
        index = self._next_index
        self._next_index += 1
        t_s = index * self.period_s
        self._backend.advance_to(t_s)
        if self._rng.random() < self._backend.config.effects.drop_prob:
            self.dropped += 1
            return None
        world = self._backend.world
        image = self.renderer.render(world.poses(), world.velocities())
        return Frame(image=image, t_s=world.time_s, index=index)


class TwinClock:
    """Implements :class:`stack.runtime.backend.Clock` in simulated time."""

    def __init__(self, backend: TwinBackend) -> None:
        self._backend = backend

    def now(self) -> float:
        return self._backend.world.time_s

    def sleep_until(self, t_s: float) -> None:
        self._backend.advance_to(t_s)


def open_twin(config: ArenaConfig, options: BackendOptions) -> Backend:
    """The twin as a :class:`~stack.runtime.backend.Backend`, with its truth and contacts."""
    return TwinBackend(config, seed=options.seed).as_backend()
