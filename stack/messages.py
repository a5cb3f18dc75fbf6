"""Messages that cross the backend boundary, the same for the twin and the hardware."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import numpy as np


@dataclass(frozen=True, slots=True)
class Frame:
    """One camera image and when it was exposed."""

    image: np.ndarray
    """H x W (grey) or H x W x 3 (BGR) uint8 pixels."""
    t_s: float
    """Capture time on the backend's clock [s]."""
    index: int
    """Frame counter of the camera, counting dropped frames too."""


@dataclass(frozen=True, slots=True)
class WheelCommand:
    """Wished wheel speeds of one robot; its on-board PID loop tracks them."""

    robot_id: int
    left_rpm: float
    right_rpm: float


class Delivery(Enum):
    SUCCESS = "success"
    LOST = "lost"


@dataclass(frozen=True, slots=True)
class DeliveryStatus:
    """The radio's report on one transmitted frame."""

    robot_id: int
    seq: int
    status: Delivery
    t_s: float
    """When the status became known [s]."""
    rssi_dbm: float | None = None


@dataclass(frozen=True, slots=True)
class BatteryReading:
    robot_id: int
    volts: float
    t_s: float

    def percent(self, empty_v: float, full_v: float) -> float:
        """Charge as the reference's GUI showed it: 0 % at empty_v, 100 % at full_v."""
        return min(max((self.volts - empty_v) / (full_v - empty_v), 0.0), 1.0) * 100.0


@dataclass(slots=True)
class RadioReport:
    """What the radio heard back since the last poll."""

    statuses: list[DeliveryStatus] = field(default_factory=list)
    batteries: list[BatteryReading] = field(default_factory=list)
