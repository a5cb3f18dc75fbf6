"""The safety filters, by the names ``safety.filter`` uses.

Each entry is a subclass of :class:`stack.safety.base.SafetyFilter`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from stack.registry import Registry

if TYPE_CHECKING:
    from stack.config.schema import ArenaConfig
    from stack.safety.base import SafetyFilter

SAFETY_FILTERS: Registry[type[SafetyFilter]] = Registry(
    "safety filter",
    {
        "barriers": "stack.safety.barriers:BarrierFilter",
        "circle_rules": "stack.safety.monitor:CollisionMonitor",
        "circle_rules_barriers": "stack.safety.rules_over_barriers:RulesOverBarriers",
        "watchdogs": "stack.safety.watchdogs:Watchdogs",
    },
)


def build_safety_filter(config: ArenaConfig, robot_ids: list[int], name: str | None = None) -> SafetyFilter:
    """The filter named ``name`` (default: ``safety.filter``) for these robots."""
    return SAFETY_FILTERS.load(name or config.safety.filter).from_config(config, robot_ids)
