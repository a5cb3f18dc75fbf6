"""Did every robot stop in time after a fault that left the stack blind to it?

A robot the stack cannot see (a stalled camera, an occluded marker) must be
stopped within its timeout: its pose goes stale ``safety.pose_timeout_s``
after the last frame that showed it, the next control tick sends a stop, the
radio carries it, the motors spin down. If every stop frame is lost, the
firmware's watchdog stops the robot ``robot.firmware_watchdog_s`` after the
last frame it did get. A check passes when the robot's true speed is below
:data:`STOPPED_M_S` (and its turn rate below :data:`STOPPED_RAD_S`) at every
sample from that deadline to the window's end.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stack.config.schema import ArenaConfig
from twin.faults import Window

STOPPED_M_S = 0.002
STOPPED_RAD_S = 0.1
SETTLE_TIME_CONSTANTS = 5
"""Motor time constants allowed for a wheel to spin down (to under 1 % of its speed)."""


@dataclass(frozen=True)
class StopBudget:
    """From a robot going unseen to its being stopped [s]."""

    by_stack_s: float
    """Stale pose, one control tick, the radio's path, spin-down: the stack's own stop."""
    by_watchdog_s: float
    """The same with every stop frame lost: the firmware's watchdog stops the robot."""


def stop_budget(config: ArenaConfig, n_robots: int, extra_latency_s: float = 0.0) -> StopBudget:
    radio = config.radio
    radio_path = n_robots * radio.frame_spacing_s + radio.latency_s + radio.latency_jitter_s + extra_latency_s
    tick = config.timing.control_period_s or 1.0 / config.camera.fps
    spin_down = SETTLE_TIME_CONSTANTS * config.robot.motor_time_constant_s
    stack = config.timing.pose_latency_s + config.safety.pose_timeout_s + tick + radio_path + spin_down
    return StopBudget(stack, stack + config.robot.firmware_watchdog_s)


OUTCOMES = ("stack", "watchdog", "late", "undecided")
"""How a check ended: stopped within the stack's budget; stopped later, within the watchdog's
(stop frames lost); not stopped within the watchdog's (a failure); or still moving at the
stack's deadline in a window that closed before the watchdog's (nothing to judge by)."""


@dataclass(frozen=True)
class StopCheck:
    kind: str
    robot_id: int
    window: Window
    stopped_after_s: float | None
    """From the window's start to the robot's coming to rest for the rest of the window
    (None: it was moving at the window's end)."""
    outcome: str
    """One of :data:`OUTCOMES`."""


class SpeedTrace:
    """The twin's true body speeds, sampled on the simulated clock."""

    def __init__(self, robot_ids: list[int]) -> None:
        self.robot_ids = robot_ids
        self._t: list[float] = []
        self._v: list[np.ndarray] = []

    def sample(self, t_s: float, velocities: np.ndarray) -> None:
        """``velocities``: (N, 3) of vx, vy [m/s] and w [rad/s] in the robots' order."""
        self._t.append(t_s)
        self._v.append(velocities.copy())

    def stopped(self) -> tuple[np.ndarray, np.ndarray]:
        """(T,) sample times and (T, N) whether each robot was stopped at each."""
        if not self._t:
            return np.empty(0), np.empty((0, len(self.robot_ids)), bool)
        v = np.stack(self._v)
        still = (np.hypot(v[:, :, 0], v[:, :, 1]) < STOPPED_M_S) & (np.abs(v[:, :, 2]) < STOPPED_RAD_S)
        return np.asarray(self._t), still


def check_stops(
    trace: SpeedTrace, windows: dict[str, list[Window]], budget: StopBudget, from_s: float, until_s: float
) -> list[StopCheck]:
    """One check per robot and blinding window (a stall blinds every robot, an occlusion one)
    that opened in [from_s, until_s) and lasted past the stack's deadline."""
    t, still = trace.stopped()
    checks = []
    for kind in ("stall", "occlusion"):
        for window in windows.get(kind, []):
            if not from_s <= window.start_s < until_s:
                continue
            end = min(window.end_s, until_s)
            if end <= window.start_s + budget.by_stack_s:
                continue
            inside = (t >= window.start_s) & (t < end)
            robots = trace.robot_ids if window.robot_id is None else [window.robot_id]
            for rid in robots:
                k = trace.robot_ids.index(rid)
                moving = np.flatnonzero(inside & ~still[:, k])
                if moving.size == 0:
                    rest_s: float | None = 0.0
                elif moving[-1] + 1 < len(t) and t[moving[-1] + 1] < end:
                    rest_s = float(t[moving[-1] + 1] - window.start_s)
                else:
                    rest_s = None
                outcome = _outcome(rest_s, end - window.start_s, budget)
                checks.append(StopCheck(kind, rid, window, rest_s, outcome))
    return checks


def _outcome(rest_s: float | None, length_s: float, budget: StopBudget) -> str:
    if rest_s is not None and rest_s <= budget.by_stack_s:
        return "stack"
    if rest_s is not None and rest_s <= budget.by_watchdog_s:
        return "watchdog"
    return "late" if length_s > budget.by_watchdog_s else "undecided"
