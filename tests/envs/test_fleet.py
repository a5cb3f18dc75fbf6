"""FleetNavigate-v0: the vector API and its autoreset, PettingZoo's checkers on one table,
seeding, the range scan against MultiNavigate's, the barriers in the compiled step."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from pettingzoo.test import parallel_api_test, parallel_seed_test

import envs
from envs.fleet import params as k
from envs.fleet.parallel import FleetParallelEnv
from envs.fleet.scenes import obstacle_arrays
from envs.fleet.vector import FleetNavigateVectorEnv
from envs.navigate import NavigateEnv, ray_map
from stack.occupancy import robot_radius_m
from stack.perception.rays import cast_fleet_rays


def make(num_envs: int = 16, **kwargs) -> FleetNavigateVectorEnv:
    env = gym.make_vec(
        envs.FLEET_ENV_ID, num_envs=num_envs, vectorization_mode="vector_entry_point", **kwargs
    )
    assert isinstance(env, FleetNavigateVectorEnv)
    return env


def to_goal(obs: np.ndarray, speed: float = 1.0) -> np.ndarray:
    """Drive at the goal: forward as the bearing's cosine (never back), turn as its sine."""
    return np.column_stack([speed * np.maximum(obs[:, 2], 0.0), obs[:, 1]])


def test_make_vec_builds_tables_of_robots_with_multinavigate_spaces():
    env = make(16, robots_per_table=4, safety="barriers")
    obs, info = env.reset(seed=0)
    assert env.tables == 4 and obs.shape == (16, 22) and obs.dtype == np.float32
    assert env.single_observation_space.contains(obs[0]) and env.observation_space.contains(obs)
    obs, rewards, terminated, truncated, info = env.step(env.action_space.sample())
    assert obs.shape == (16, 22) and rewards.shape == terminated.shape == truncated.shape == (16,)
    assert env.observation_space.contains(obs)
    assert set(info) >= {"distance_m", "_distance_m", "contacts", "is_success", "t_s"}


def test_pettingzoo_api_and_seed_tests_pass_on_one_table():
    parallel_api_test(FleetParallelEnv(robots=4), num_cycles=30)
    parallel_seed_test(lambda: FleetParallelEnv(robots=4), num_cycles=60)


def test_bad_arguments_say_what_was_wrong():
    with pytest.raises(
        ValueError, match=r"num_envs \(10\) must be a positive multiple of robots_per_table \(4\)"
    ):
        make(10, robots_per_table=4)
    with pytest.raises(ValueError, match="safety must be one of"):
        make(4, robots_per_table=4, safety="fences")
    with pytest.raises(ValueError, match="action must be one of"):
        make(4, robots_per_table=4, action="torque")
    with pytest.raises(ValueError, match="scenario 'four_robots' has 4 robots .* robots_per_table is 2"):
        make(4, robots_per_table=2, layout="four_robots").reset(seed=0)
    env = make(4, robots_per_table=4)
    with pytest.raises(RuntimeError, match="step before reset"):
        env.step(np.zeros((4, 2)))
    with pytest.raises(ValueError, match="takes no options"):
        env.reset(options={"scenario": "maze"})


def rollout(env: FleetNavigateVectorEnv, seed: int, steps: int) -> tuple[np.ndarray, np.ndarray]:
    obs, _ = env.reset(seed=seed)
    rewards = []
    for _ in range(steps):
        obs, reward, *_ = env.step(to_goal(obs, 0.6))
        rewards.append(reward)
    return obs, np.array(rewards)


def test_the_same_seed_gives_the_same_run_and_each_table_its_own_layout():
    env = make(8, robots_per_table=4, random_obstacles=3)
    first = rollout(env, 7, 40)
    again = rollout(make(8, robots_per_table=4, random_obstacles=3), 7, 40)
    np.testing.assert_array_equal(first[0], again[0])
    np.testing.assert_array_equal(first[1], again[1])
    env.reset(seed=7)
    tables = env.engine.circles[:, :, :].copy(), env.engine.goals.copy()
    assert not np.allclose(env.engine.goals[:4], env.engine.goals[4:])  # tables differ
    env.reset(seed=8)
    assert not np.allclose(env.engine.goals, tables[1])  # another seed, other episodes


def test_the_scan_reads_the_obstacles_and_robots_as_multinavigate_does():
    table = FleetParallelEnv(layout="four_robots", safety=None)
    table.reset(seed=0)
    config = NavigateEnv._load("four_robots")
    engine = table.engine
    expected = cast_fleet_rays(ray_map(config), engine.poses, engine.angles, 0.5, robot_radius_m(config))
    engine.observe()
    # the distance field's rays stop short of the outline itself, by up to three 4 mm cells
    # (its cells' values are their centres', less half a diagonal), and a ray that passes
    # that close by a corner stops there
    longer = engine.ranges - expected
    assert longer.min() > -0.001
    assert np.mean(longer < 0.012) > 0.9 and np.median(longer) < 0.005


def test_the_obstacles_are_the_twins_convex_pieces():
    config = NavigateEnv._load("four_robots")
    circles, pieces = obstacle_arrays(list(config.scenario.obstacles))
    np.testing.assert_allclose(circles, [[0.6, 0.4, 0.07]])
    assert len(pieces) == 4  # the box, the L in two, the triangle
    for piece in pieces:
        x, y = piece[:, 0], piece[:, 1]
        assert np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)) > 0  # counter-clockwise


def drive_antipodal(safety: str | None, steps: int = 600) -> tuple[int, float, float]:
    """Sixteen robots on a ring driven at full speed at the opposite point: contacts, the
    share of the way they made, and the closest two robots' centres came [m]."""
    env = FleetParallelEnv(
        robots=16, layout="antipodal", safety=safety, end_on_contact=False, time_limit_s=60.0
    )
    observations, _ = env.reset(seed=3)
    trip = env.engine.distance.copy()
    closest = math.inf
    for _ in range(steps):
        if not env.agents:
            break
        obs = np.array([observations[a] for a in env.agents])
        actions = dict(zip(env.agents, to_goal(obs), strict=True))
        observations, *_ = env.step(actions)
        xy = env.poses[:, :2]
        gaps = np.hypot(*(xy[:, None, :] - xy[None, :, :]).transpose(2, 0, 1)) + np.eye(16)
        closest = min(closest, float(gaps.min()))
    made = 1.0 - float(env.engine.distance.sum() / trip.sum())
    return int(env._contacts.sum()), made, closest


def test_barriers_keep_the_robots_apart_where_driving_straight_collides():
    contacts, _, _ = drive_antipodal(None, steps=300)
    assert contacts > 0
    contacts, made, closest = drive_antipodal("barriers")
    assert contacts == 0
    assert closest > 2 * 0.03  # never closer than two half bodies: their squares never met
    # and not frozen: they drove into the middle, where (with no deadlock breaker in the
    # environment: the policy's to learn) the crowd jams
    assert made > 0.2


def test_a_robot_home_ends_its_episode_and_starts_again_on_the_next_step():
    env = make(4, robots_per_table=4, layout="random", random_obstacles=0, safety=None)
    obs, _ = env.reset(seed=1)
    for _ in range(2000):
        obs, rewards, terminated, truncated, info = env.step(to_goal(obs))
        if terminated.any():
            break
    k = int(np.flatnonzero(terminated & info["is_success"])[0])
    assert rewards[k] > 10.0 - 0.1  # the bonus, less a step's time
    goal_before = env.engine.goals[k].copy()
    obs, rewards, terminated, truncated, info = env.step(to_goal(obs))
    assert rewards[k] == 0.0 and not terminated[k] and info["t_s"][k] == 0.0
    assert not np.allclose(env.engine.goals[k], goal_before)
    assert obs[k, 3] == 0.0  # it stands at its new start


def reference_ranges(engine, table: int) -> np.ndarray:
    """Table ``table``'s rays by brute force, with nothing culled: the nearest crossing of
    each ray with the table's edge, every circle, every edge of every piece (0 from inside
    one), and every other robot's disc ahead of it, capped at the range."""
    p = engine.params
    width, height, limit, radius = p[k.P_WIDTH], p[k.P_HEIGHT], p[k.P_RAY_RANGE], p[k.P_RAY_RADIUS]
    n = engine.n
    poses = engine.poses[table * n : (table + 1) * n]
    out = np.full((n, len(engine.angles)), limit)
    for a, (x, y, heading) in enumerate(poses):
        for r, angle in enumerate(engine.angles):
            d = np.array([math.cos(heading + angle), math.sin(heading + angle)])
            hits = [limit]
            with np.errstate(divide="ignore"):
                edges = [t for t in (-x / d[0], (width - x) / d[0], -y / d[1], (height - y) / d[1]) if t > 0]
            hits.append(min(edges))
            for cx, cy, cr in engine.circles[table, : engine.n_circles[table]]:
                o = np.array([cx - x, cy - y])
                along, gap2 = o @ d, o @ o - cr * cr
                if gap2 <= 0:
                    hits.append(0.0)
                elif along > 0 and o @ o - along**2 <= cr * cr:
                    hits.append(along - math.sqrt(cr * cr - (o @ o - along**2)))
            for q in range(engine.n_polys[table]):
                piece = engine.polys[table, q, : engine.n_verts[table, q]]
                edges_ab = np.stack([piece, np.roll(piece, -1, axis=0)], axis=1)
                cross = [(b[0] - a_[0]) * (y - a_[1]) - (b[1] - a_[1]) * (x - a_[0]) for a_, b in edges_ab]
                if min(cross) >= 0:  # inside (counter-clockwise)
                    hits.append(0.0)
                    continue
                for a_, b in edges_ab:
                    e = b - a_
                    denominator = d[0] * (-e[1]) - d[1] * (-e[0])
                    if abs(denominator) < 1e-15:
                        continue
                    w = a_ - np.array([x, y])
                    t = (w[0] * (-e[1]) - w[1] * (-e[0])) / denominator
                    u = (d[0] * w[1] - d[1] * w[0]) / denominator
                    if t >= 0 and 0 <= u <= 1:
                        hits.append(t)
            for b, (ox, oy, _) in enumerate(poses):
                o = np.array([ox - x, oy - y])
                along = o @ d
                if b != a and along > 0 and o @ o - along**2 <= radius * radius:
                    hits.append(max(along - math.sqrt(max(radius * radius - (o @ o - along**2), 0.0)), 0.0))
            out[a, r] = min(hits)
    return out


def test_the_compiled_scan_is_the_brute_force_scan_of_random_tables():
    """Every ray of 4 random tables of 16 robots among random obstacles, against the nearest
    crossing found with nothing culled (the kernel skips pieces and robots out of reach)."""
    env = FleetNavigateVectorEnv(4 * 16, robots_per_table=16, safety=None)
    env.reset(seed=5)
    engine = env.engine
    engine.observe()
    assert engine.n_polys.sum() > 4 and engine.n_circles.sum() > 0  # pieces and circles to meet
    for table in range(4):
        expected = reference_ranges(engine, table)
        np.testing.assert_allclose(engine.ranges[table * 16 : (table + 1) * 16], expected, atol=1e-9)
