"""The twin's own controls in the console: pause, resume, speed, and a box laid on the table.

They need a backend whose clock is simulated (pause, speed) or that can lay an
obstacle (a box); any other backend refuses them, saying why. A box is
checked before it is laid: on the table, and on no robot.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

from stack.runtime.fleet import CommandRefused
from stack.runtime.loop import Pacing

if TYPE_CHECKING:
    from stack.runtime.backend import Backend
    from stack.runtime.mission import Mission

PACED = frozenset({"pause", "resume", "speed"})


class TwinControls:
    def __init__(self, pacing: Pacing) -> None:
        self.pacing = pacing

    def handle(self, message: Any, mission: Mission | None, backend: Backend | None) -> dict[str, Any]:
        kind = message.type
        if kind in PACED and (backend is None or not backend.simulated_clock):
            raise CommandRefused(f"{kind}: a control of the twin's; this console drives the real table")
        if kind == "pause":
            self.pacing.pause()
            if mission is not None:
                mission.commands.stop_all()
        elif kind == "resume":
            self.pacing.resume()
        elif kind == "speed":
            self.pacing.speed = None if message.speed == "max" else float(message.speed)
        elif kind == "add_box":
            if mission is None or backend is None:
                raise CommandRefused("add_box: no mission is open")
            lay_box(message, mission, backend)
        return self.state()

    def state(self) -> dict[str, Any]:
        return {"paused": self.pacing.paused, "speed": self.pacing.speed}


def lay_box(message: Any, mission: Mission, backend: Backend) -> None:
    """Lay the box of an ``add_box`` message, or refuse it (off the table, on a robot)."""
    import numpy as np

    from stack.config.schema import RectObstacle
    from stack.geometry import obstacle_outline, signed_distance_to_polygon

    if backend.add_obstacle is None:
        raise CommandRefused("add_box: a control of the twin's; this console drives the real table")
    config = mission.config
    box = RectObstacle(
        kind="rect", center_m=message.center_m, size_m=message.size_m, angle_deg=message.angle_deg
    )
    outline = obstacle_outline(box)
    w, h = config.table.width_m, config.table.height_m
    if (
        outline[:, 0].min() < 0
        or outline[:, 1].min() < 0
        or outline[:, 0].max() > w
        or outline[:, 1].max() > h
    ):
        raise CommandRefused("the box must lie on the table")
    reach = config.robot.body_size_m * math.sqrt(0.5)
    known = np.array([robot.pose for robot in mission.view().robots])
    truth = backend.truth() if backend.truth is not None else known
    for rid, pose in zip(mission.ids, truth, strict=True):
        if signed_distance_to_polygon(pose[:2], outline) < reach:
            raise CommandRefused(f"the box would land on robot {rid}")
    backend.add_obstacle(box)
