"""Configuration: typed models, TOML loading with includes, validation."""

from stack.config.schema import ArenaConfig  # noqa: I001  (schema first: checks needs it)
from stack.config.loader import (
    CONFIG_DIR,
    DEFAULT_SCENARIO,
    SCENARIO_DIR,
    ConfigError,
    config_from_dict,
    load_config,
    resolve_scenario,
)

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
