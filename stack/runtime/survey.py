"""The survey before a mission: frames until the table is calibrated and every robot seen."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stack.config.schema import ArenaConfig
from stack.occupancy import OccupancyMap, map_from_config
from stack.perception.pipeline import Perception
from stack.perception.types import Observation
from stack.runtime.backend import Camera
from stack.runtime.errors import SurveyFailed
from stack.runtime.poses import FleetPoses

__all__ = ["Survey", "SurveyFailed", "survey"]


@dataclass(frozen=True)
class Survey:
    obstacles: list[np.ndarray]
    """Obstacle outlines in table metres."""
    occupancy: OccupancyMap
    """The map with the guard band, built once from ``obstacles``."""
    observation: Observation


def survey(
    config: ArenaConfig, camera: Camera, perception: Perception, poses: FleetPoses, max_frames: int = 90
) -> Survey:
    """Read up to ``max_frames`` frames; map the obstacles of the first that shows everything."""
    for _ in range(max_frames):
        frame = camera.read()
        if frame is None:
            continue
        observation = perception.process(frame, obstacles=True, refresh=True)
        poses.take_observation(observation, frame.t_s)
        if observation.calibrated and set(poses.ids) <= set(observation.robots):
            poses.last_frame_s = frame.t_s
            return Survey(observation.obstacles, map_from_config(config, observation.obstacles), observation)
    if not perception.calibration.calibrated:
        why = "the table is not calibrated (fewer than two reference markers seen)"
    else:
        why = f"robots {poses.never_seen()} not seen"
    raise SurveyFailed(f"survey failed after {max_frames} frames: {why}")
