"""The mission's view: what a page reads, equal to what the mission's parts hold."""

from __future__ import annotations

import dataclasses

import pytest

from tests.conftest import build_config

ROBOTS = [
    {"id": 1, "start_xy_m": [0.20, 0.40], "start_heading_deg": 0.0, "goal_xy_m": [0.60, 0.40]},
    {"id": 3, "start_xy_m": [0.20, 0.65], "start_heading_deg": 90.0},
]


def test_the_view_says_what_the_mission_holds_and_cannot_be_changed(twin_mission):
    twin, mission = twin_mission(
        build_config("four_robots", ROBOTS, [], control={"pid": {"linear_speed_m_s": 0.05}})
    )
    before = mission.view()
    assert before.frame_age_s is None and before.iteration == 0 and before.lost is None
    mission.survey()
    mission.commands.plan_all()
    mission.commands.start_all()
    for _ in range(20):
        mission.tick()
    view = mission.view()
    assert view.iteration == 20 and view.frame_age_s == pytest.approx(0.0, abs=0.1)
    assert [r.id for r in view.robots] == [1, 3]
    one, three = view.robots
    assert (
        (one.state, three.state) == ("running", "idle") and one.goal_m == (0.6, 0.4) and three.goal_m is None
    )
    assert one.pose == pytest.approx(tuple(mission._parts.poses.poses[0]))
    last = mission.snapshot().records.rows(1)[-1]
    assert (one.v_m_s, one.w_rad_s) == (last.v_m_s, last.w_rad_s) and one.seen and one.delivery is not None
    with pytest.raises(dataclasses.FrozenInstanceError):
        one.state = "done"  # type: ignore[misc]
