"""A stage of the tick: the devices a run cannot go on without, the radio's coordinator and
the camera.

The first device lost stops every robot, is kept by the command surface (which then refuses
what that device took away) and published as a :class:`DeviceLost`. While the camera is
silent past ``safety.camera_timeout_s`` the tick goes no further: every running robot is
held (``CAMERA``) until frames come again.
"""

from __future__ import annotations

import logging
from typing import TYPE_CHECKING

from stack.runtime.events import DeviceLost
from stack.runtime.fleet import RobotState
from stack.safety.holds import CAMERA

if TYPE_CHECKING:
    from stack.runtime.parts import MissionParts

log = logging.getLogger(__name__)


class DeviceWatch:
    def __init__(self, parts: MissionParts) -> None:
        self._parts = parts
        self._radio = parts.backend.radio
        self._camera_timeout_s = parts.config.safety.camera_timeout_s
        self.camera_stopped = False
        """Whether the camera's silence has stopped the robots (until its next frame)."""

    def check(self, now: float) -> bool:
        """Whether this tick goes on: False while the camera is silent past its timeout."""
        parts = self._parts
        gone = self._radio.lost()
        if gone is not None and parts.commands.lost is None:
            self._lost(now, "coordinator", gone)
        if now - parts.poses.last_frame_s > self._camera_timeout_s:
            self._camera_silent(now)
            return False
        self.camera_stopped = False
        return True

    def _lost(self, now: float, what: str, why: str) -> None:
        parts = self._parts
        lost = parts.commands.lost = DeviceLost(parts.clock.since_start(now), what, why)
        log.error("%s lost at %.2f s: %s; stopping every robot", what, lost.t_s, why)
        self._radio.stop_all()
        parts.bus.publish(lost)

    def _camera_silent(self, now: float) -> None:
        parts = self._parts
        if not self.camera_stopped:
            last = parts.poses.last_frame_s
            if parts.commands.lost is None:  # which sends the stop
                at = parts.clock.since_start(last)
                self._lost(now, "camera", f"no frame for {now - last:.2f} s (the last exposed at {at:.2f} s)")
            else:
                self._radio.stop_all()
            self.camera_stopped = True
        for rid, slot in parts.fleet.slots.items():
            if slot.state == RobotState.RUNNING:
                parts.safety.impose(rid, CAMERA, now)
