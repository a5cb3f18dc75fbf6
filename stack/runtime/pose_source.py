"""Where the loop's poses come from: the camera through perception, or the twin's truth.

``camera`` is the stack's normal way on both backends. ``truth`` takes the
backend's ground truth as its camera delivers frames, as late (state-feedback
runs for fast experiments; only a backend that has a truth offers it).
``sense`` waits for the next poses (a loop paced by its camera); ``poll``
takes what has arrived (a loop at its own rate).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

if TYPE_CHECKING:
    from stack.messages import Frame
    from stack.perception.pipeline import Perception
    from stack.perception.types import Observation
    from stack.runtime.backend import Camera, Clock, PoseFeed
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

    def poll(self, poses: FleetPoses) -> Sensing:
        """Write the newest poses that have arrived into ``poses``, without waiting (a
        Sensing with no frame when none has)."""
        ...


class CameraPoses:
    def __init__(self, camera: Camera, perception: Perception, clock: Clock) -> None:
        self.camera, self.perception, self.clock = camera, perception, clock

    def sense(self, poses: FleetPoses) -> Sensing:
        return self._take(self.camera.read(), poses)

    def poll(self, poses: FleetPoses) -> Sensing:
        return self._take(self.camera.poll(), poses)

    def _take(self, frame: Frame | None, poses: FleetPoses) -> Sensing:
        now = self.clock.now()
        if frame is None:
            return Sensing(now)
        poses.last_frame_s = frame.t_s
        observation = self.perception.process(frame, obstacles=False)
        poses.take_observation(observation, frame.t_s)
        return Sensing(now, frame, observation)


class TruthPoses:
    def __init__(self, feed: PoseFeed, clock: Clock) -> None:
        self.feed, self.clock = feed, clock

    def sense(self, poses: FleetPoses) -> Sensing:
        t_s, truth = self.feed.read()
        poses.take_truth(truth, t_s)
        return Sensing(self.clock.now())

    def poll(self, poses: FleetPoses) -> Sensing:
        delivered = self.feed.poll()
        if delivered is not None:
            poses.take_truth(delivered[1], delivered[0])
        return Sensing(self.clock.now())
