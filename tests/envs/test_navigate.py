"""The Navigate environment: Gymnasium's checker, determinism, endings, rays, bad options."""

from __future__ import annotations

import math
import warnings

import cv2
import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import envs
from envs.navigate import NavigateEnv


@pytest.mark.parametrize(
    "kwargs", [{}, {"observation": "camera"}, {"action": "wheels", "random_obstacles": 4}]
)
def test_gymnasium_checker_passes(kwargs):
    env = gym.make(envs.ENV_ID, **kwargs)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the checker's warnings count as failures here
        check_env(env.unwrapped)


def test_the_id_resolves_with_and_without_importing_the_module():
    assert isinstance(gym.make("envs:microbot_arena/Navigate-v0").unwrapped, NavigateEnv)
    assert isinstance(gym.make(envs.ENV_ID).unwrapped, NavigateEnv)


def rollout(seed, steps=60, **kwargs):
    env = NavigateEnv(**kwargs)
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(0)
    trajectory = [obs]
    for _ in range(steps):
        obs, reward, terminated, truncated, _ = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
        trajectory.append(np.append(obs, reward))
        if terminated or truncated:
            break
    return trajectory


def test_same_seed_same_trajectory():
    a = rollout(3, random_obstacles=5)
    b = rollout(3, random_obstacles=5)
    c = rollout(4, random_obstacles=5)
    assert len(a) == len(b)
    diverged = [k for k, (x, y) in enumerate(zip(a, b, strict=True)) if not np.array_equal(x, y)]
    assert not diverged, f"step {diverged[0]}: {a[diverged[0]]} against {b[diverged[0]]}"
    assert not np.array_equal(a[0], c[0])


def aim_and_drive(env, obs, steps=400):
    """A simple expert for an open table: turn towards the goal, drive at half speed."""
    for _ in range(steps):
        sin_b, cos_b = obs[1], obs[2]
        bearing = math.atan2(sin_b, cos_b)
        v = 0.5 if abs(bearing) < 0.3 else 0.0
        obs, reward, terminated, truncated, info = env.step(
            np.array([v, np.clip(bearing, -0.3, 0.3)], np.float32)
        )
        if terminated or truncated:
            return obs, reward, terminated, truncated, info
    return obs, reward, terminated, truncated, info


def open_table(tmp_path, goal=(0.9, 0.4)):
    from stack.config import CONFIG_DIR

    path = tmp_path / "open.toml"
    path.write_text(
        f'include = "{(CONFIG_DIR / "arena.toml").as_posix()}"\n'
        "[[scenario.robots]]\nid = 1\nstart_xy_m = [0.3, 0.4]\nstart_heading_deg = 90.0\n"
        f"goal_xy_m = [{goal[0]}, {goal[1]}]\n"
    )
    return str(path)


def test_reaching_the_goal_terminates_with_the_bonus(tmp_path):
    env = NavigateEnv(scenario=open_table(tmp_path))
    obs, _ = env.reset(seed=0)
    _, reward, terminated, truncated, info = aim_and_drive(env, obs)
    assert terminated and not truncated and info["is_success"]
    assert reward > 10.0
    assert info["distance_m"] <= env.goal_tolerance_m
    # the episode's figures, as a mission reports them: 0.6 m from (0.3, 0.4) to (0.9, 0.4)
    figures = info["figures"]
    assert 0.6 - env.goal_tolerance_m <= figures["driven_length_m"] < 0.6 * 1.05
    assert figures["max_v_m_s"] <= env.drive.max_speed_m_s + 1e-9
    assert figures["max_heading_error_deg"] == pytest.approx(90.0, abs=1.0)  # it starts facing +y
    assert figures["ise_position_m2s"] > 0 and figures["total_variation_rpm"] > 0


def test_a_contact_ends_the_episode_and_costs(tmp_path):
    env = NavigateEnv(scenario=open_table(tmp_path))
    env.reset(seed=0)
    for _ in range(400):  # straight up into the table edge
        _, reward, terminated, truncated, info = env.step(np.array([1.0, 0.0], np.float32))
        if terminated:
            break
    assert terminated and not info["is_success"] and info["contacts"] == 1
    assert reward < -4.0


def test_time_runs_out_as_a_truncation(tmp_path):
    env = NavigateEnv(scenario=open_table(tmp_path), time_limit_s=1.0)
    env.reset(seed=0)
    steps = 0
    while True:
        steps += 1
        _, _, terminated, truncated, info = env.step(np.zeros(2, np.float32))
        assert ("figures" in info) == (terminated or truncated)
        if terminated or truncated:
            break
    assert truncated and not terminated
    assert steps == round(1.0 / (env.substeps * env.world.step_s))
    # standing still for 1 s 0.6 m from the goal: ISE = 0.36 m^2 s, nothing driven
    assert info["figures"]["iterations"] == steps
    assert info["figures"]["ise_position_m2s"] == pytest.approx(0.36, rel=0.02)
    assert info["figures"]["driven_length_m"] == 0.0


def test_range_readings_match_the_distance_to_the_edge(tmp_path):
    env = NavigateEnv(scenario=open_table(tmp_path), n_rays=4, max_range_m=1.0)
    obs, _ = env.reset(seed=0)
    ahead, left, behind, right = obs[6:] * env.max_range_m  # heading +y: ahead is the top edge
    assert ahead == pytest.approx(0.4, abs=0.01)
    assert left == pytest.approx(0.3, abs=0.01)
    assert behind == pytest.approx(0.4, abs=0.01)
    assert right == pytest.approx(0.9, abs=0.01)


def test_bad_options_are_refused_by_name():
    with pytest.raises(ValueError, match="observation must be one of \\('state', 'camera'\\), got 'lidar'"):
        NavigateEnv(observation="lidar")
    with pytest.raises(ValueError, match="unknown scenario 'nowhere'"):
        NavigateEnv(scenario="nowhere")
    env = NavigateEnv()
    with pytest.raises(ValueError, match="unknown scenario 'atlantis'"):
        env.reset(options={"scenario": "atlantis"})
    with pytest.raises(ValueError, match="unknown option 'gravity'"):
        env.reset(options={"gravity": 9.81})


def test_async_vector_env_with_two_workers_runs():
    vector = gym.vector.AsyncVectorEnv([lambda: gym.make(envs.ENV_ID) for _ in range(2)])
    try:
        obs, _ = vector.reset(seed=[1, 2])
        assert obs.shape == (2, 6 + 16)
        for _ in range(5):
            obs, reward, terminated, truncated, _ = vector.step(vector.action_space.sample())
        assert obs.shape == (2, 22) and reward.shape == (2,)
    finally:
        vector.close()


def test_a_camera_observation_is_the_full_frame_averaged_down():
    """Rendered small (twice its size) for speed, it looks as the full camera's frame does."""
    env = NavigateEnv(observation="camera", render_mode="rgb_array")
    observation, _ = env.reset(seed=0)
    full = cv2.resize(env.render(), (96, 64), interpolation=cv2.INTER_AREA)
    difference = np.abs(observation.astype(int) - full.astype(int))
    assert observation.shape == (64, 96, 3) and difference.mean() < 1.0 and np.median(difference) == 0


def test_render_gives_the_camera_frame():
    env = NavigateEnv(render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (720, 1280, 3) and frame.dtype == np.uint8
