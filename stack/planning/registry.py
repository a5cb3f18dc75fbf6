"""The planners, by the names ``planner.planner`` and ``arena plan --planner`` use.

Each entry is a :class:`stack.planning.search.TreeSearch`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from stack.registry import Registry

if TYPE_CHECKING:
    from stack.planning.search import TreeSearch

PLANNERS: Registry[TreeSearch] = Registry(
    "planner",
    {
        "rrtstar": "stack.planning.rrtstar:rrtstar",
        "informed": "stack.planning.rrtstar:informed_rrtstar",
    },
)
