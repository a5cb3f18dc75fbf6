"""MultiNavigate: PettingZoo's API and seed tests, the monitor in the loop, the expert baseline."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test, parallel_seed_test

from envs import multi_navigate_v0
from envs.expert import success_rate


def test_pettingzoo_parallel_api_and_seed_tests_pass():
    parallel_api_test(multi_navigate_v0.parallel_env(), num_cycles=100)
    parallel_seed_test(lambda: multi_navigate_v0.parallel_env())


def test_one_agent_per_robot_with_navigate_spaces():
    env = multi_navigate_v0.parallel_env()
    observations, infos = env.reset(seed=0)
    assert env.agents == ["robot_1", "robot_2", "robot_3", "robot_4"]
    assert all(obs.shape == (22,) for obs in observations.values())
    assert env.action_space("robot_3").shape == (2,)


def head_on(monitor, safety=None):
    """Robots 1 and 2 of a two-robot table driven straight at each other."""
    env = multi_navigate_v0.parallel_env(
        scenario=TWO, monitor=monitor, safety=safety, end_on_contact=False, time_limit_s=6.0
    )
    env.reset(seed=0)
    touched = False
    while env.agents:
        _, _, _, _, infos = env.step({agent: np.array([0.4, 0.0], np.float32) for agent in env.agents})
        touched |= any(info["contacts"] > 0 for info in infos.values())
    return touched


TWO = None


@pytest.fixture(autouse=True)
def two_robot_table(tmp_path):
    from stack.config import CONFIG_DIR

    global TWO
    path = tmp_path / "two.toml"
    path.write_text(
        f'include = "{(CONFIG_DIR / "arena.toml").as_posix()}"\n'
        "[[scenario.robots]]\nid = 1\nstart_xy_m = [0.3, 0.4]\nstart_heading_deg = 0.0\n"
        "goal_xy_m = [1.0, 0.4]\n"
        "[[scenario.robots]]\nid = 2\nstart_xy_m = [0.9, 0.4]\nstart_heading_deg = 180.0\n"
        "goal_xy_m = [0.2, 0.4]\n"
    )
    TWO = str(path)


def test_the_collision_monitor_in_the_loop_prevents_a_head_on_contact():
    assert head_on(monitor=False)
    assert not head_on(monitor=True)
    assert not head_on(monitor=True, safety="barriers")


def across(monitor: bool, scenario: str = "antipodal_16", time_limit_s: float = 20.0) -> bool:
    """Agents each driven at full speed at the opposite point of a circle; whether any touched
    another."""
    env = multi_navigate_v0.parallel_env(
        scenario=scenario, monitor=monitor, safety="barriers", end_on_contact=False, time_limit_s=time_limit_s
    )
    env.reset(seed=0)
    touched = False
    while env.agents:
        poses = env.world.poses()
        actions = {}
        for k, agent in enumerate(env.possible_agents):
            if agent in env.agents:
                bearing = math.atan2(*(env.goals[k] - poses[k, :2])[::-1])
                error = math.atan2(math.sin(bearing - poses[k, 2]), math.cos(bearing - poses[k, 2]))
                actions[agent] = np.array([0.2 * max(math.cos(error), 0.0), error], np.float32)
        _, _, _, _, infos = env.step(actions)
        touched |= any(info["contacts"] > 0 for info in infos.values())
    return touched


def test_sixteen_agents_driven_blindly_across_a_circle_never_touch_through_the_barriers():
    assert across(monitor=False)  # the policy alone crashes them into each other
    assert not across(monitor=True)


def test_fifty_agents_driven_blindly_into_the_centre_never_touch_through_the_barriers():
    """antipodal_50's swarm for the 6 s it takes them to meet at the centre, and 4 s more."""
    assert across(monitor=False, scenario="antipodal_50", time_limit_s=10.0)
    assert not across(monitor=True, scenario="antipodal_50", time_limit_s=10.0)


def test_an_unknown_safety_filter_is_refused():
    with pytest.raises(Exception, match="unknown safety filter 'bariers'"):
        multi_navigate_v0.parallel_env(scenario=TWO, monitor=True, safety="bariers")


def test_other_robots_show_in_the_range_readings():
    env = multi_navigate_v0.parallel_env(scenario=TWO, n_rays=4, max_range_m=1.0)
    observations, _ = env.reset(seed=0)
    ahead = observations["robot_1"][6] * 1.0  # robot 2 is 0.6 m ahead, a robot radius nearer
    assert ahead == pytest.approx(0.6 - 0.06 * math.sqrt(0.5), abs=0.005)


def test_each_agents_info_says_how_far_it_is_now():
    env = multi_navigate_v0.parallel_env(scenario=TWO)
    env.reset(seed=0)
    _, _, _, _, infos = env.step({agent: np.array([1.0, 0.0], np.float32) for agent in env.agents})
    now = np.linalg.norm(env.world.poses()[:, :2] - env.goals, axis=1)
    assert [infos[agent]["distance_m"] for agent in env.possible_agents] == pytest.approx(now)


def test_unknown_scenario_is_refused():
    with pytest.raises(ValueError, match="unknown scenario 'nowhere'"):
        multi_navigate_v0.parallel_env(scenario="nowhere")


def test_the_expert_solves_seeded_navigate_episodes():
    rate, outcomes = success_rate(episodes=5, seed=100)
    assert rate == 1.0, outcomes


def test_random_obstacles_are_seeded_and_keep_clear_of_robots_and_goals():
    a = multi_navigate_v0.parallel_env(random_obstacles=5)
    b = multi_navigate_v0.parallel_env()
    obs_a, _ = a.reset(seed=7)
    obs_b, _ = b.reset(seed=7, options={"random_obstacles": 5})
    assert len(a.config.scenario.obstacles) == 5
    assert a.config.scenario.obstacles == b.config.scenario.obstacles
    assert all(np.array_equal(obs_a[k], obs_b[k]) for k in obs_a)
    a.reset(seed=8)
    assert a.config.scenario.obstacles != b.config.scenario.obstacles


def test_each_agent_leaves_with_its_figures():
    env = multi_navigate_v0.parallel_env(scenario="four_robots", time_limit_s=0.5)
    env.reset(seed=0)
    last = {}
    while env.agents:
        _, _, _, _, infos = env.step({a: np.array([0.2, 0.0], np.float32) for a in env.agents})
        last.update({a: i for a, i in infos.items() if "figures" in i})
    assert set(last) == set(env.possible_agents)
    for info in last.values():
        figures = info["figures"]
        assert figures["iterations"] == 30  # 0.5 s at 60 decisions per second
        assert figures["max_v_m_s"] == pytest.approx(0.2 * env.drive.max_speed_m_s)
        # the wheels follow the command through the first-order motor lag tau:
        # distance = v (T - tau (1 - exp(-T / tau)))
        tau = env.config.robot.motor_time_constant_s
        expected = figures["max_v_m_s"] * (0.5 - tau * (1 - math.exp(-0.5 / tau)))
        assert figures["driven_length_m"] == pytest.approx(expected, rel=0.02)


@pytest.mark.parametrize("gap_m", [-1e-6, 0.0, 1e-6, 0.05])
def test_a_robot_at_the_edge_of_the_scans_reach_reads_as_the_disc_it_is(gap_m):
    """Robot 2 straight ahead of robot 1, its centre ``gap_m`` beyond the range and a radius:
    the reading is the disc's near side, or the range where that lies beyond it (the scan
    meets only the robots within reach, and none that counts is dropped)."""
    from stack.occupancy import build_map
    from stack.perception.rays import cast_fleet_rays

    empty = build_map([], width_m=2.0, height_m=2.0, resolution_m=0.004, guard_m=0.0)
    max_range_m, radius_m = 0.3, 0.05
    ahead_m = max_range_m + radius_m + gap_m
    poses = np.array([[1.0, 1.0, 0.0], [1.0 + ahead_m - 1e-3, 1.0, 0.0], [1.0, 1.0 + ahead_m - 0.02, 0.0]])
    poses[1, 0] += 1e-3  # not on a grid of round numbers
    rays = cast_fleet_rays(empty, poses, np.array([0.0, math.pi / 2]), max_range_m, radius_m)
    assert rays[0, 0] == pytest.approx(min(ahead_m - radius_m, max_range_m), abs=1e-12)
    assert rays[0, 1] == pytest.approx(min(ahead_m - 0.02 - radius_m, max_range_m), abs=1e-12)
