"""A program's commands, checked: what ``step`` returned must be robot ids on the table with
finite (v, w) pairs, or the job ends saying which robot and what was wrong; a command past
what the wheels can do is scaled to their limit, keeping its curvature, and counted."""

from __future__ import annotations

import math
import reprlib
from dataclasses import dataclass
from typing import Any

import numpy as np

from lab.program_ends import ProgramFailed
from stack.kinematics import within_wheels

_cut = reprlib.Repr()
_cut.maxlong, _cut.maxstring, _cut.maxother, _cut.maxlist = 24, 40, 40, 4
_short = _cut.repr
"""A returned value in a message, cut short (a reply may be up to 1 MiB)."""


@dataclass
class Clipping:
    """Commands past the wheels' limits over a run."""

    robot_steps: int = 0
    """Robot-steps whose command was scaled to the wheels' limit."""
    worst_ratio: float = 1.0
    """The largest wheel speed asked for, over the limit."""
    together_steps: int = 0
    """Of :attr:`robot_steps`, those whose speed and turn rate were each within their most
    alone (``max_speed_m_s``, ``max_turn_rad_s``) but not together."""


class CommandCheck:
    def __init__(self, robot_ids: list[int], wheel_speed_m_s: float, half_base_m: float) -> None:
        self.ids = robot_ids
        self.index = {rid: k for k, rid in enumerate(robot_ids)}
        self.wheel_speed = wheel_speed_m_s
        self.half_base = half_base_m
        self.clipping = Clipping()

    def __call__(self, pairs: Any) -> tuple[np.ndarray, np.ndarray]:
        """(v, w) for every robot, in the order of the ids, from the (id, command) pairs; a
        robot left out gets (0, 0)."""
        n = len(self.ids)
        v, w = np.zeros(n), np.zeros(n)
        if not isinstance(pairs, list):
            raise ProgramFailed("malformed", "step returned something that is not a dict")
        for pair in pairs:
            if not (isinstance(pair, list) and len(pair) == 2):
                raise ProgramFailed("malformed", "step returned something that is not a dict")
            key, command = pair
            if not isinstance(key, int) or isinstance(key, bool):
                raise ProgramFailed("malformed", f"step returned the key {_short(key)}: robot ids are ints")
            if key not in self.index:
                on = ", ".join(map(str, self.ids))
                raise ProgramFailed(
                    "unknown_robot", f"step commanded robot {_short(key)}, which is not on the table ({on})"
                )
            if not (isinstance(command, list) and len(command) == 2 and all(map(_number, command))):
                raise ProgramFailed(
                    "malformed",
                    f"robot {key}'s command is {_short(command)}: expected (v_m_s, w_rad_s), two numbers",
                )
            try:
                command = [float(x) for x in command]
            except OverflowError:
                raise ProgramFailed(
                    "malformed",
                    f"robot {key}'s command is {_short(command)}: a number outside float range "
                    f"(at most {_FLOAT_MAX:.3g} in size)",
                ) from None
            if not all(math.isfinite(x) for x in command):
                raise ProgramFailed(
                    "non_finite", f"robot {key}'s command is ({command[0]}, {command[1]}): not finite"
                )
            v[self.index[key]], w[self.index[key]] = command
        return self._within_wheels(v, w)

    def _within_wheels(self, v: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        alone = (np.abs(v) <= self.wheel_speed * (1 + 1e-9)) & (
            np.abs(w) * self.half_base <= self.wheel_speed * (1 + 1e-9)
        )
        v, w, load = within_wheels(v, w, self.wheel_speed, self.half_base)
        over = load > 1.0 + 1e-9
        if over.any():
            self.clipping.robot_steps += int(over.sum())
            self.clipping.together_steps += int((over & alone).sum())
            self.clipping.worst_ratio = max(self.clipping.worst_ratio, float(load.max()))
        return v, w


_FLOAT_MAX = 1.7976931348623157e308


def _number(x: Any) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool)
