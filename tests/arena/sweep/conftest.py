"""Sweep specs written by the tests: a small planning study on SMALL's first robot."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from tests.conftest import SMALL

PLAN_SPEC = """
[sweep]
name = "small_plan"
cell = "plan"
seeds = 3

[grid]
scenario = ["{scenario}"]
"planner.planner" = ["rrtstar", "informed"]
"planner.nodes" = [300, 600]

[report]
figures = ["time_s", "cost_m"]

[[reference]]
where = {{ "planner.nodes" = 300 }}
figures = {{ cost_m = 0.5 }}

[[plot]]
x = "planner.nodes"
y = "cost_m"
group = "planner.planner"

[[finding]]
text = "more nodes, shorter routes"
y = "cost_m"
decreases_with = "planner.nodes"
"""


@pytest.fixture
def small_scenario(tmp_path: Path) -> str:
    path = tmp_path / "small.toml"
    path.write_text(SMALL)
    return str(path)


@pytest.fixture
def write_spec(tmp_path: Path, small_scenario: str) -> Callable[..., Path]:
    """``write_spec(text=PLAN_SPEC, name="spec.toml")``: the spec with ``{scenario}`` filled in."""

    def write(text: str = PLAN_SPEC, name: str = "spec.toml") -> Path:
        path = tmp_path / name
        path.write_text(text.format(scenario=small_scenario))
        return path

    return write
