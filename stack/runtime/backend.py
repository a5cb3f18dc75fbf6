"""The three interfaces every backend implements: camera, radio and clock, and their bundle.

The runtime loop only talks to these, so a mission that runs on the twin runs
on the table. Call order per control round: ``camera.read()``, then
``radio.send_wheels(...)``, then ``clock.sleep_until(...)``.

A backend (the registry in :mod:`run.backends` opens one by name) is a
:class:`Backend`: the three, the ground truth and contacts where it has them
(the twin), and how to close its devices.
"""

from __future__ import annotations

from collections.abc import Callable, Collection, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Protocol, runtime_checkable

from stack.messages import Frame, RadioReport, WheelCommand

if TYPE_CHECKING:
    import numpy as np

    from stack.config.schema import Obstacle


@runtime_checkable
class Camera(Protocol):
    def read(self) -> Frame | None:
        """The newest frame not read yet, waiting for one; None when the camera dropped it
        (or, on a real camera, gave none in time)."""
        ...

    def poll(self) -> Frame | None:
        """The newest frame not read yet if one has arrived, else None at once (a loop that
        runs at its own rate takes frames as they come)."""
        ...


@runtime_checkable
class PoseFeed(Protocol):
    """Ground-truth poses delivered as the camera's frames are (a backend with a truth)."""

    def read(self) -> tuple[float, np.ndarray]:
        """(exposure time [s], (N, 3) poses) of the next delivery, waiting for it."""
        ...

    def poll(self) -> tuple[float, np.ndarray] | None:
        """The newest delivery not read yet if one has arrived, else None at once."""
        ...


@runtime_checkable
class Radio(Protocol):
    def send_wheels(self, commands: Sequence[WheelCommand]) -> list[int]:
        """Queue one frame per command, sent one after another; returns their sequence numbers."""
        ...

    def request_battery(self, robot_id: int) -> None:
        """Ask one robot for its battery voltage; the reply arrives through :meth:`poll`."""
        ...

    def stop_all(self, robot_ids: Collection[int] | None = None) -> dict[int, int]:
        """Send every robot (or those of ``robot_ids``) a stop, ahead of anything queued;
        returns each one's stop frame's sequence number (its delivery status says whether
        it arrived: :func:`stack.runtime.stopping.stop_and_confirm`)."""
        ...

    def poll(self) -> RadioReport:
        """Delivery statuses and battery replies received since the last poll."""
        ...

    def unreachable(self) -> set[int]:
        """Robots whose last ``radio.unreachable_after`` frames in a row all failed."""
        ...

    def delivery_rates(self) -> dict[int, float]:
        """Per robot, the fraction of frames sent so far that were delivered (1.0 before any)."""
        ...

    def lost(self) -> str | None:
        """Why the radio can reach no robot any more (its coordinator is gone), or None."""
        ...


@runtime_checkable
class Clock(Protocol):
    def now(self) -> float:
        """Seconds on the backend's time base."""
        ...

    def sleep_until(self, t_s: float) -> None:
        """Return once the backend's time has reached ``t_s`` (the twin steps its physics)."""
        ...


class BackendUnavailable(RuntimeError):
    """A backend cannot be opened (a missing device, a missing option); the message says which."""


@dataclass(frozen=True, kw_only=True)
class BackendOptions:
    """What opening a backend may need besides the config."""

    seed: int = 0
    """The twin's noise, losses and drops."""
    devices: Mapping[str, str] = field(default_factory=dict)
    """The backend's own arguments, by the names its declaration gives them
    (:class:`run.backends.BackendArgument`): the real table's serial port and camera."""


@dataclass(kw_only=True)
class Backend:
    name: str
    camera: Camera
    radio: Radio
    clock: Clock
    truth: Callable[[], np.ndarray] | None = None
    """Ground-truth (N, 3) poses in the scenario's robot order, where the backend knows them."""
    truth_feed: PoseFeed | None = None
    """The ground truth delivered on the camera's timing (state-feedback runs)."""
    contacts: Callable[[], list[dict]] | None = None
    """Ground-truth contacts so far, where the backend knows them."""
    add_obstacle: Callable[[Obstacle], None] | None = None
    """Lay an obstacle on the table, where the backend can (the twin)."""
    simulated_clock: bool = False
    """Its clock is simulated (the twin): the loop may pace it to a speed, or pause it. A real
    table's clock is the wall's, and its devices pace the loop."""
    engine: object | None = None
    """The simulation behind it (the twin's), for a caller that asks for its ground truth
    explicitly (tests, soak checks, the lab's check); None on a real table."""
    closers: list[Callable[[], None]] = field(default_factory=list)
    """Called in order by :meth:`close` (the radio first: closing it stops the robots)."""

    def close(self) -> None:
        for close in self.closers:
            close()
        self.closers.clear()
