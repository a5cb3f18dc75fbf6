from __future__ import annotations

import pytest

from stack.config import load_config
from stack.geometry import obstacle_outline
from stack.occupancy import map_from_config


def scenario_map(name: str):
    config = load_config(name)
    return config, map_from_config(config, [obstacle_outline(o) for o in config.scenario.obstacles])


@pytest.fixture(scope="session")
def maze():
    return scenario_map("maze")


@pytest.fixture(scope="session")
def rooms():
    return scenario_map("concave_rooms")
