"""A stage of the tick: who drives with what. A robot driven by hand takes its operator's
last (v, w) until it lapses (``safety.manual_timeout_s``, the dead man); one that is neither
driving its route nor driven by hand asks (0, 0)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from stack.runtime.fleet import RobotState

if TYPE_CHECKING:
    from stack.runtime.fleet import Fleet


def blend_manual(fleet: Fleet, v: np.ndarray, w: np.ndarray, driving: np.ndarray, now: float) -> np.ndarray:
    """Put the operator's commands into the controller's (v, w) (in place, in the fleet's order)
    and stop those not ``driving``; returns which of those stand at their goal, done (a robot
    the filter may move aside for another)."""
    home = np.zeros(len(fleet.ids), bool)
    for k, rid in enumerate(fleet.ids):
        slot = fleet.slots[rid]
        if slot.state == RobotState.MANUAL and slot.manual is not None and now <= slot.manual[2]:
            v[k], w[k] = slot.manual[0], slot.manual[1]
        elif not driving[k]:
            v[k] = w[k] = 0.0
            home[k] = slot.state == RobotState.DONE
    return home
