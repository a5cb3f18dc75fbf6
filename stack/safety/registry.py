"""The safety filters, by the names ``safety.filter`` uses.

Each entry is a subclass of :class:`stack.safety.base.SafetyFilter`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from stack.registry import Registry

if TYPE_CHECKING:
    from stack.config.schema import ArenaConfig
    from stack.safety.base import SafetyFilter
    from stack.safety.holds import HoldReason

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


def hold_reasons() -> tuple[HoldReason, ...]:
    """Every reason a robot may be held for: the watchdogs' (every filter's), then those each
    registered filter declares beside its rules (its ``hold_reasons``), each once. Imports
    every filter; one name declared as two different reasons is refused, naming the filters."""
    from stack.safety.holds import WATCHDOGS

    declared = {reason.name: (reason, "every filter") for reason in WATCHDOGS}
    for name in SAFETY_FILTERS:
        for reason in SAFETY_FILTERS.load(name).hold_reasons:
            known, by = declared.setdefault(reason.name, (reason, f"safety filter {name!r}"))
            if known != reason:
                raise ValueError(
                    f"hold reason {reason.name!r} is declared twice, differently: by {by} and by"
                    f" safety filter {name!r}"
                )
    return tuple(reason for reason, _ in declared.values())
