"""The plug-ins of docs/extending.md are real: each, registered as the page says, passes the
contract every entry of its registry passes (tests/test_plugins.py) and does its job on the
twin."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from stack.control.registry import CONTROLLERS
from stack.occupancy import build_map
from stack.planning.collision import route_is_valid
from stack.planning.planner import plan_route
from stack.planning.registry import PLANNERS
from stack.registry import Entry, Registry
from stack.runtime.mission import Mission
from stack.safety.registry import SAFETY_FILTERS
from tests import test_plugins
from tests.conftest import build_config
from twin.backend import TwinBackend

EXAMPLES = Path(__file__).resolve().parents[1] / "docs" / "examples"


@pytest.fixture
def register(monkeypatch) -> Iterator[None]:
    """The three examples in their registries, as docs/extending.md registers them, for one test."""
    monkeypatch.syspath_prepend(str(EXAMPLES))
    entries: list[tuple[Registry, str, str | Entry]] = [
        (PLANNERS, "plain_rrt", Entry("plain_rrt:plain_rrt", settings="PlainRRTSettings")),
        (CONTROLLERS, "go_to_point", "go_to_point:GoToPoint"),
        (SAFETY_FILTERS, "keep_distance", "keep_distance:KeepDistance"),
    ]
    for registry, name, line in entries:
        # the registry's own reading of a line (Registry.__init__), undone after the test
        scratch: Registry = Registry(registry.kind, {name: line})
        monkeypatch.setitem(registry._paths, name, scratch._paths[name])
        if name in scratch._settings:
            monkeypatch.setitem(registry._settings, name, scratch._settings[name])
    yield
    for registry, name, _ in entries:
        registry._loaded.pop(name, None)


def test_the_plain_rrt_passes_the_planner_contract(register):
    test_plugins.test_every_planner_finds_a_valid_route_round_a_wall_and_repeats_it_per_seed("plain_rrt")
    test_plugins.test_every_planner_reports_an_enclosed_goal_as_unsolved_with_the_closest_branch("plain_rrt")


def test_the_plain_rrt_plans_through_the_maze(register):
    config = build_config("maze")
    outlines = [np.array(o.points_m) for o in config.scenario.obstacles if o.kind == "polygon"]
    occupancy = build_map(outlines, width_m=1.2, height_m=0.8, resolution_m=0.004, guard_m=0.04)
    params = config.planner.model_copy(update={"planner": "plain_rrt", "nodes": 4000})
    robot = config.scenario.robots[0]
    result = plan_route(occupancy, robot.start_xy_m, robot.goal_xy_m, params, seed=3)
    assert result.solved and route_is_valid(occupancy, result.route)


def test_go_to_point_passes_the_controller_contract_and_brings_four_robots_home(register, twin_mission):
    test_plugins.test_every_controller_brings_a_fleet_of_unicycles_to_its_targets("go_to_point")
    test_plugins.test_every_controller_keeps_a_routes_ends("go_to_point")
    twin, mission = twin_mission(build_config("four_robots"), controller="go_to_point")
    mission.survey()
    mission.commands.plan_all()
    mission.commands.start_all()
    report = mission.run(300.0)
    assert all(r.reached for r in report.robots.values()), report.robots
    assert len(twin.world.contacts) == 0


def test_keep_distance_passes_the_filter_contract_and_keeps_a_head_on_pair_apart(register):
    test_plugins.test_every_safety_filter_lets_robots_far_apart_drive("keep_distance")
    test_plugins.test_every_safety_filter_stops_a_robot_it_cannot_see_or_reach("keep_distance")
    for meeting in test_plugins.MEETINGS:
        test_plugins.test_every_filter_that_keeps_robots_apart_does_so_where_they_meet(
            "keep_distance", meeting
        )
    robots = [
        {"id": 1, "start_xy_m": [0.30, 0.40], "start_heading_deg": 0.0, "goal_xy_m": [0.90, 0.40]},
        {"id": 2, "start_xy_m": [0.90, 0.40], "start_heading_deg": 180.0, "goal_xy_m": [0.30, 0.40]},
    ]
    config = build_config("four_robots", robots, [], control={"pid": {"linear_speed_m_s": 0.04}})
    twin = TwinBackend(config, seed=0)
    mission = Mission(config, twin.as_backend(), feedback="truth", safety="keep_distance", planner_workers=1)
    try:
        mission.survey()
        mission.commands.plan_all()
        mission.commands.start_all()
        report = mission.run(30.0)
    finally:
        mission.close()
    assert len(twin.world.contacts) == 0
    assert {h["reason"] for h in report.holds} == {"ahead"}  # they met, and waited
    gap = np.hypot(*(twin.world.poses()[0, :2] - twin.world.poses()[1, :2]))
    assert gap > config.robot.body_size_m


def test_the_examples_own_their_settings_tables(register):
    """A new plug-in is its module (with its settings model) and a registry line: its table
    in a config reaches it, checked as strictly as every table."""
    from stack.config import ConfigError
    from stack.control.registry import build_controller
    from stack.safety.registry import build_safety_filter

    config = build_config(
        "four_robots",
        control={"go_to_point": {"top_speed_m_s": 0.05}},
        safety={"keep_distance": {"distance_m": 0.12}},
    )
    assert build_controller(config, 4, "go_to_point").top_speed_m_s == 0.05
    assert build_safety_filter(config, [1, 2], "keep_distance").distance_m == 0.12
    with pytest.raises(ConfigError, match=r"safety\.keep_distance\.distance: Extra inputs are not permitted"):
        build_config("four_robots", safety={"keep_distance": {"distance": 0.12}})


def test_the_plain_rrt_owns_its_settings_table(register):
    """A new planner with settings is its module and one registry line: its table reaches it
    (a goal out of reach of every node joins no branch), checked as strictly as every table,
    and the config reference lists it."""
    from arena.config_reference import reference
    from stack.config import ConfigError

    planner = {"planner": "plain_rrt", "nodes": 4000, "goal_bias": 0.0}
    config = build_config("four_robots", planner=planner)
    wall = np.array([[0.55, 0.0], [0.65, 0.0], [0.65, 0.6], [0.55, 0.6]])  # no straight line
    occupancy = build_map([wall], width_m=1.2, height_m=0.8, resolution_m=0.004, guard_m=0.04)
    near = plan_route(occupancy, (0.3, 0.3), (0.9, 0.3), config.planner, seed=3)
    tight = build_config("four_robots", planner={**planner, "plain_rrt": {"goal_reach_m": 1e-6}})
    far = plan_route(occupancy, (0.3, 0.3), (0.9, 0.3), tight.planner, seed=3)
    assert near.solved and not far.solved
    with pytest.raises(ConfigError, match=r"planner\.plain_rrt\.goal_reach: Extra inputs are not permitted"):
        build_config("four_robots", planner={"plain_rrt": {"goal_reach": 0.1}})
    assert "## `[planner.plain_rrt]`" in reference() and "| `goal_reach_m` | number | `0.1` |" in reference()
