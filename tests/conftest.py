"""Shared fixtures: small configs built in code, so tests state their setup."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import pytest

from stack.config import ArenaConfig, config_from_dict, load_config


@pytest.fixture
def make_config() -> Callable[..., ArenaConfig]:
    """Base config of the project with selected sections replaced.

    ``make_config(robots=[...], obstacles=[...], robot={"motor_time_constant_s": 0})``
    """

    def build(
        robots: list[dict[str, Any]] | None = None,
        obstacles: list[dict[str, Any]] | None = None,
        **sections: dict[str, Any],
    ) -> ArenaConfig:
        base = load_config("four_robots").model_dump(mode="json")
        base["scenario"]["robots"] = robots if robots is not None else []
        base["scenario"]["obstacles"] = obstacles if obstacles is not None else []
        for name, values in sections.items():
            base[name].update(values)
        return config_from_dict(base, source="<test config>")

    return build
