"""Configuration: typed models, TOML loading with includes, validation.

The names below are imported on first use (PEP 562), so that ``stack.config.paths``
and the registries can be read without loading the schema and numpy.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from stack.config.paths import CONFIG_DIR, DEFAULT_SCENARIO, SCENARIO_DIR

if TYPE_CHECKING:
    from stack.config.loader import ConfigError, config_from_dict, load_config, resolve_scenario
    from stack.config.schema import ArenaConfig

_LAZY = {
    "ArenaConfig": "stack.config.schema",
    "ConfigError": "stack.config.loader",
    "config_from_dict": "stack.config.loader",
    "load_config": "stack.config.loader",
    "resolve_scenario": "stack.config.loader",
}

__all__ = [
    "ArenaConfig",
    "CONFIG_DIR",
    "ConfigError",
    "config_from_dict",
    "DEFAULT_SCENARIO",
    "SCENARIO_DIR",
    "load_config",
    "resolve_scenario",
]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'stack.config' has no attribute {name!r}")
