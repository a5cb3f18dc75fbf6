"""A run seen from another process: the newest camera frame, drawn over as the video's
(``live.jpg``), and each robot's pose, goal and state (``live.json``), written to a folder a
few times a second of wall time. The lab server serves them for the console's Lab panel,
which shows a running job live without a connection into the job's process.

Each file is written whole and then moved into place, so a reader never sees half of one.
Drawing and encoding a 640 px frame costs the loop about 3 ms, at 4 Hz about 1 % of its time.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from stack.runtime.events import Ticked
    from stack.runtime.mission import Mission

JPEG_QUALITY = 80
LIVE_STATE, LIVE_FRAME = "live.json", "live.jpg"


class LiveView:
    def __init__(self, folder: Path, mission: Mission, *, hz: float = 4.0, max_width: int = 640) -> None:
        from stack.runtime.events import Ticked

        self.folder = folder
        self.mission = mission
        self.period_s = 1.0 / hz
        self.max_width = max_width
        self.written = 0
        self._last = -float("inf")
        self._unwritten: Ticked | None = None
        """The newest tick, when the rate limit skipped it: :meth:`close` writes it."""
        folder.mkdir(parents=True, exist_ok=True)
        mission.bus.subscribe(self._tick, Ticked)

    def _tick(self, event: Ticked) -> None:
        now = time.monotonic()
        if now - self._last < self.period_s:
            self._unwritten = event
            return
        self._last = now
        self._write(event)

    def close(self) -> None:
        """The run's last tick, whatever the rate: a viewer sees how it ended."""
        if self._unwritten is not None:
            self._write(self._unwritten)

    def _write(self, event: Ticked) -> None:
        self._unwritten = None
        state = self.state(event)
        if event.frame is not None and event.observation is not None:
            import cv2

            from run.video import drawn_frame

            drawn = drawn_frame(self.mission.snapshot(), event.frame.image, event.observation, self.max_width)
            ok, jpeg = cv2.imencode(".jpg", drawn, [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
            if ok:
                write_whole(self.folder / LIVE_FRAME, jpeg.tobytes())
                state["frame"] = self.written = self.written + 1
        write_whole(self.folder / LIVE_STATE, json.dumps(state).encode())

    def state(self, event: Ticked) -> dict[str, Any]:
        """The tick's time and every robot's pose [m, m, rad], goal [m] and state."""
        robots = []
        for robot, pose in zip(self.mission.view().robots, event.poses.tolist(), strict=True):
            goal = None if robot.goal_m is None else list(robot.goal_m)
            robots.append({"id": robot.id, "pose": pose, "goal": goal, "state": robot.state})
        table = self.mission.config.table
        return {
            "t_s": event.t_s,
            "table_m": [table.width_m, table.height_m],
            "robots": robots,
            "frame": self.written,
        }


def write_whole(path: Path, data: bytes) -> None:
    """``data`` into ``path`` as one piece: written beside it, then moved into place."""
    partial = path.with_name(path.name + ".partial")
    partial.write_bytes(data)
    os.replace(partial, path)
