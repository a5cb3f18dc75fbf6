"""Open-loop drives of the twin: robots wander on fixed wheel patterns.

A drive exercises physics, camera and radio through the backend interfaces,
as a mission will, without perception or control in the loop.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from stack.messages import Frame, WheelCommand
from twin.backend import TwinBackend
from twin.contacts import Contact


@dataclass(frozen=True, kw_only=True)
class WanderPattern:
    """Each robot drives loops of its own: wheel speeds swing around a cruise speed.

    left = max * (cruise + swing sin(2 pi t / period + phase)),
    right = max * (cruise - swing sin(2 pi t / period + phase)).
    """

    robot_ids: tuple[int, ...]
    max_rpm: float
    cruise: float = 0.35
    swing: float = 0.25
    periods_s: tuple[float, ...] = ()
    phases: tuple[float, ...] = ()

    @classmethod
    def seeded(cls, robot_ids: list[int], max_rpm: float, rng: np.random.Generator) -> WanderPattern:
        n = len(robot_ids)
        return cls(
            robot_ids=tuple(robot_ids),
            max_rpm=max_rpm,
            periods_s=tuple(rng.uniform(3.0, 6.0, n)),
            phases=tuple(rng.uniform(0, 2 * math.pi, n)),
        )

    def commands(self, t_s: float) -> list[WheelCommand]:
        out = []
        for rid, period, phase in zip(self.robot_ids, self.periods_s, self.phases, strict=True):
            turn = self.swing * math.sin(2 * math.pi * t_s / period + phase)
            out.append(
                WheelCommand(rid, self.max_rpm * (self.cruise + turn), self.max_rpm * (self.cruise - turn))
            )
        return out


@dataclass(kw_only=True)
class DriveResult:
    duration_s: float
    frames: int
    dropped: int
    wall_s: float
    contacts: list[Contact] = field(default_factory=list)

    @property
    def real_time_factor(self) -> float:
        return self.duration_s / self.wall_s if self.wall_s > 0 else math.inf


def drive_open_loop(
    backend: TwinBackend,
    pattern: WanderPattern,
    duration_s: float,
    on_frame: Callable[[Frame], None] | None = None,
    on_progress: Callable[[float], None] | None = None,
) -> DriveResult:
    """Run the pattern at the camera rate for ``duration_s`` of simulated time."""
    started = time.perf_counter()
    frames = 0
    while True:
        frame = backend.camera.read()
        now = backend.clock.now()
        if now > duration_s:
            break
        if frame is not None:
            frames += 1
            if on_frame is not None:
                on_frame(frame)
        backend.radio.send_wheels(pattern.commands(now))
        backend.radio.poll()
        if on_progress is not None:
            on_progress(now)
    backend.radio.stop_all()
    return DriveResult(
        duration_s=duration_s,
        frames=frames,
        dropped=backend.camera.dropped,
        wall_s=time.perf_counter() - started,
        contacts=list(backend.world.contacts.contacts),
    )
