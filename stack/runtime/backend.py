"""The three interfaces every backend implements: camera, radio and clock.

The runtime loop only talks to these, so a mission that runs on the twin runs
on the table. Call order per control round: ``camera.read()``, then
``radio.send_wheels(...)``, then ``clock.sleep_until(...)``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol, runtime_checkable

from stack.runtime.messages import Frame, RadioReport, WheelCommand


@runtime_checkable
class Camera(Protocol):
    def read(self) -> Frame | None:
        """The newest frame not read yet, or None when the camera dropped it."""
        ...


@runtime_checkable
class Radio(Protocol):
    def send_wheels(self, commands: Sequence[WheelCommand]) -> list[int]:
        """Queue one frame per command, sent one after another; returns their sequence numbers."""
        ...

    def request_battery(self, robot_id: int) -> None:
        """Ask one robot for its battery voltage; the reply arrives through :meth:`poll`."""
        ...

    def stop_all(self) -> None:
        """Send every robot a stop, ahead of anything queued."""
        ...

    def poll(self) -> RadioReport:
        """Delivery statuses and battery replies received since the last poll."""
        ...


@runtime_checkable
class Clock(Protocol):
    def now(self) -> float:
        """Seconds on the backend's time base."""
        ...

    def sleep_until(self, t_s: float) -> None:
        """Return once the backend's time has reached ``t_s`` (the twin steps its physics)."""
        ...
