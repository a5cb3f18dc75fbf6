"""The controllers, by the names ``control.controller`` and ``arena run --controller`` use.

Each entry is a class following :class:`stack.control.base.Controller`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from stack.registry import Registry

if TYPE_CHECKING:
    from stack.config.schema import ArenaConfig
    from stack.control.base import Controller

CONTROLLERS: Registry[type[Controller]] = Registry(
    "controller",
    {
        "pid": "stack.control.heading_pid:HeadingPID",
        "ik": "stack.control.inverse_kinematics:InverseKinematics",
    },
)


def build_controller(config: ArenaConfig, n_robots: int, name: str | None = None) -> Controller:
    """The controller named ``name`` (default: ``control.controller``) for ``n_robots``."""
    return CONTROLLERS.load(name or config.control.controller).from_config(config, n_robots)
