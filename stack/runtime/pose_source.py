"""Where the loop's poses come from: the camera through perception, or the twin's truth.

``camera`` is the stack's normal way on both backends. ``truth`` reads the
backend's ground truth once per camera period (state-feedback runs for fast
experiments; only a backend that has a truth offers it).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

if TYPE_CHECKING:
    import numpy as np

    from stack.perception.pipeline import Perception
    from stack.perception.types import Observation
    from stack.runtime.backend import Camera, Clock
    from stack.runtime.messages import Frame
    from stack.runtime.poses import FleetPoses

FEEDBACKS = ("camera", "truth")


@dataclass(frozen=True, slots=True)
class Sensing:
    t_s: float
    """The backend's time when the poses were taken [s]."""
    frame: Frame | None = None
    observation: Observation | None = None


class PoseSource(Protocol):
    def sense(self, poses: FleetPoses) -> Sensing:
        """Wait for the next poses and write them into ``poses``."""
        ...


class CameraPoses:
    def __init__(self, camera: Camera, perception: Perception, clock: Clock) -> None:
        self.camera, self.perception, self.clock = camera, perception, clock

    def sense(self, poses: FleetPoses) -> Sensing:
        frame = self.camera.read()
        now = self.clock.now()
        if frame is None:
            return Sensing(now)
        poses.last_frame_s = frame.t_s
        observation = self.perception.process(frame, obstacles=False)
        poses.take_observation(observation, frame.t_s)
        return Sensing(now, frame, observation)


class TruthPoses:
    def __init__(self, truth: Callable[[], np.ndarray], clock: Clock, period_s: float) -> None:
        self.truth, self.clock, self.period_s = truth, clock, period_s

    def sense(self, poses: FleetPoses) -> Sensing:
        now = self.clock.now() + self.period_s
        self.clock.sleep_until(now)
        poses.take_truth(self.truth(), now)
        return Sensing(now)
