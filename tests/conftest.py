"""Shared fixtures: configs built in code, so tests state their setup, and missions on the twin."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any

import pytest

from stack.config import ArenaConfig, config_from_dict, load_config


def build_config(
    scenario: str | None = None,
    robots: list[dict[str, Any]] | None = None,
    obstacles: list[dict[str, Any]] | None = None,
    **sections: dict[str, Any],
) -> ArenaConfig:
    """A config with selected sections updated key by key.

    ``scenario=None``: the project's base config with no robots and no obstacles
    unless given; a scenario name keeps that scenario's robots and obstacles unless
    given. ``build_config("maze", control={"linear_speed_m_s": 0.04})``."""
    base = load_config(scenario or "four_robots").model_dump(mode="json")
    if scenario is None or robots is not None:
        base["scenario"]["robots"] = robots or []
    if scenario is None or obstacles is not None:
        base["scenario"]["obstacles"] = obstacles or []
    for name, values in sections.items():
        base[name].update(values)
    return config_from_dict(base, source="<test config>")


@pytest.fixture
def make_config() -> Callable[..., ArenaConfig]:
    """:func:`build_config` as a fixture."""
    return build_config


@pytest.fixture
def twin_mission() -> Iterator[Callable[..., Any]]:
    """``twin_mission(config, feedback="truth", seed=0, controller=None)`` -> (twin, mission),
    the mission closed at the end of the test."""
    from arena.twin_mission import twin_mission as build

    missions = []

    def make(config: ArenaConfig, feedback: str = "truth", seed: int = 0, controller: str | None = None):
        twin, mission = build(config, feedback=feedback, seed=seed, controller=controller, planner_workers=1)
        missions.append(mission)
        return twin, mission

    yield make
    for mission in missions:
        mission.close()
