"""ONNX policies in the lab: the manifest, the observation the lab builds (the environment's
own), the model's actions, and a policy checked on the twin as a program is."""

from __future__ import annotations

import numpy as np
import pytest

from envs.multi_navigate_v0 import MultiNavigateEnv
from envs.navigate import NavigateEnv
from lab.contract import Info, Observation
from lab.policy import OnnxPolicy, PolicyError, PolicyManifest
from lab.process import ProgramFailed, ProgramProcess
from stack.geometry import obstacle_outline
from stack.occupancy import robot_radius_m
from tests.lab.onnx_models import mlp, steer_to_goal
from tests.lab.test_check import check_head_on


def policy_files(tmp_path, manifest: str = 'env = "Navigate-v0"\n', name: str = "policy"):
    model = steer_to_goal(tmp_path / f"{name}.onnx")
    (tmp_path / f"{name}.toml").write_text(manifest)
    return model


@pytest.mark.parametrize(
    ("text", "says"),
    [
        ('env = "CartPole-v1"\n', "env: 'CartPole-v1', expected one of Navigate-v0, MultiNavigate-v0"),
        ("n_rays = 16\n", "no env"),
        ('env = "Navigate-v0"\nrays = 16\n', "unknown key(s) rays"),
        ('env = "Navigate-v0"\nn_rays = 0\n', "n_rays: 0, expected a whole number from 1 to 360"),
        ('env = "Navigate-v0"\nmax_range_m = -1\n', "max_range_m: -1, expected a positive number"),
        ('env = "Navigate-v0"\nmax_range_m = nan\n', "max_range_m: nan"),
        ("env = Navigate\n", "policy.toml: not TOML"),
    ],
)
def test_a_bad_manifest_is_refused_naming_its_key(text, says):
    with pytest.raises(PolicyError, match="policy.toml") as error:
        PolicyManifest.parse(text, "policy.toml")
    assert says in str(error.value)


def test_a_manifest_round_trips_and_is_read_off_the_environment_it_was_trained_on():
    manifest = PolicyManifest.for_env(NavigateEnv(n_rays=8, max_range_m=0.4, time_limit_s=20.0))
    assert manifest == PolicyManifest("Navigate-v0", 8, 0.4, 20.0)
    assert PolicyManifest.parse(manifest.dumps()) == manifest
    assert PolicyManifest.for_env(MultiNavigateEnv()).env == "MultiNavigate-v0"
    with pytest.raises(PolicyError, match="state observations"):
        PolicyManifest.for_env(NavigateEnv(observation="camera"))


def test_a_model_without_its_manifest_fails_before_its_process_starts(tmp_path):
    model = steer_to_goal(tmp_path / "policy.onnx")
    process = ProgramProcess(model, tmp_path / "scratch", tmp_path / "out.txt")
    with pytest.raises(ProgramFailed, match="no manifest policy.toml beside policy.onnx") as failed:
        process.start()
    assert failed.value.kind == "malformed"


def _info(env: NavigateEnv | MultiNavigateEnv) -> Info:
    config = env.config
    return Info(
        robot_ids=tuple(r.id for r in config.scenario.robots),
        table_m=(config.table.width_m, config.table.height_m),
        dt_s=1 / 30,
        goals={r.id: tuple(r.goal_xy_m) for r in config.scenario.robots},
        max_speed_m_s=env.drive.max_speed_m_s,
        max_turn_rad_s=env.max_w,
        robot_radius_m=robot_radius_m(config),
        goal_tolerance_m=0.01,
    )


def _seen(env: NavigateEnv | MultiNavigateEnv, poses: np.ndarray, t_s: float) -> Observation:
    config = env.config
    return Observation(
        t_s=t_s,
        dt_s=1 / 30,
        poses={r.id: tuple(p) for r, p in zip(config.scenario.robots, poses.tolist(), strict=True)},
        goals={r.id: tuple(r.goal_xy_m) for r in config.scenario.robots},
        obstacles=[obstacle_outline(o).tolist() for o in config.scenario.obstacles],
    )


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_lab_builds_the_observation_navigate_gives_its_policy(tmp_path, seed):
    env = NavigateEnv(random_obstacles=4, random_start_goal=True)
    expected, _ = env.reset(seed=seed)  # at rest: the lab's velocities (pose differences) are zero too
    policy = OnnxPolicy.load(policy_files(tmp_path))
    policy.setup(_info(env))
    ids, features = policy.observe(_seen(env, env.world.poses(), env.t_s))
    assert ids == [env.config.scenario.robots[0].id]
    np.testing.assert_allclose(features[0], expected, atol=1e-6)
    assert np.any(features[0, 6:] < 1.0)  # some ray meets an obstacle or an edge


def test_the_lab_builds_multinavigate_s_observation_its_rays_stopped_by_the_robots(tmp_path):
    env = MultiNavigateEnv(scenario="four_robots")
    observations, _ = env.reset(seed=3)
    policy = OnnxPolicy.load(policy_files(tmp_path, 'env = "MultiNavigate-v0"\ntime_limit_s = 60.0\n'))
    policy.setup(_info(env))
    ids, features = policy.observe(_seen(env, env.world.poses(), 0.0))
    assert ids == env.ids
    np.testing.assert_allclose(features, np.stack([observations[a] for a in env.possible_agents]), atol=1e-6)


def test_velocities_come_from_the_poses_change_and_robots_at_their_goal_are_left_out(tmp_path):
    policy = OnnxPolicy.load(policy_files(tmp_path))
    policy.setup(Info((1, 2), (1.2, 0.8), 0.1, {1: (0.9, 0.4), 2: (0.3, 0.3)}, 0.25, 10.0, 0.04, 0.01))
    goals = {1: (0.9, 0.4), 2: (0.3, 0.3)}
    policy.observe(Observation(0.0, 0.1, {1: (0.5, 0.4, 0.0), 2: (0.3, 0.3, 0.0)}, goals, []))
    ids, features = policy.observe(
        Observation(0.1, 0.1, {1: (0.51, 0.4, 0.2), 2: (0.3, 0.3, 0.0)}, goals, [])
    )
    assert ids == [1]  # robot 2 is at its goal
    v = 0.1 * np.cos(0.2)  # 0.01 m along x in 0.1 s, seen along a heading of 0.2 rad
    assert features[0, 3] == pytest.approx(v / 0.25, rel=1e-6)
    assert features[0, 4] == pytest.approx(2.0 / 10.0, rel=1e-6)  # 0.2 rad in 0.1 s
    assert features[0, 5] == pytest.approx((1 - 0.1 / 30.0) * 2 - 1, rel=1e-6)


def test_the_model_s_actions_are_its_graph_s_within_float_precision(tmp_path):
    rng = np.random.default_rng(0)
    layers = [
        (rng.normal(size=(22, 32)), rng.normal(size=32)),
        (rng.normal(size=(32, 2)) * 0.1, rng.normal(size=2) * 0.1),
    ]
    model = mlp(tmp_path / "policy.onnx", layers)
    (tmp_path / "policy.toml").write_text('env = "Navigate-v0"\n')
    observations = rng.uniform(-1, 1, size=(1000, 22))
    hidden = np.maximum(observations @ layers[0][0] + layers[0][1], 0.0)
    expected = np.clip(hidden @ layers[1][0] + layers[1][1], -1.0, 1.0)
    np.testing.assert_allclose(OnnxPolicy.load(model).actions(observations), expected, atol=1e-5)


def test_actions_become_commands_within_the_wheels_as_the_environment_turns_them(tmp_path):
    policy = OnnxPolicy.load(policy_files(tmp_path))
    goal = (0.6, 0.4 + 0.1 * np.sqrt(3))  # 60 degrees to the robot's left
    policy.setup(Info((1,), (1.2, 0.8), 0.1, {1: goal}, 0.25, 10.0, 0.04, 0.01))
    v, w = policy.step(Observation(0.0, 0.1, {1: (0.5, 0.4, 0.0)}, {1: goal}, []))[1]
    wish_v, wish_w = 0.4 * 0.5 * 0.25, np.sqrt(3) / 2 * 10.0
    load = (wish_v + wish_w * 0.025) / 0.25  # the faster wheel over its limit
    assert load > 1
    assert v == pytest.approx(wish_v / load, rel=1e-6) and w == pytest.approx(wish_w / load, rel=1e-6)


def test_a_policy_passes_the_check_and_drives_both_robots_home_through_the_barriers(tmp_path):
    report = check_head_on(tmp_path, policy_files(tmp_path), 40.0)
    verdict = report.as_json()
    assert verdict["passed"] and verdict["contacts"] == 0, verdict["violations"]
    assert verdict["robots_home"] == 2
    assert verdict["safety"]["changed_share"] > 0.0  # head on: the filter had to bend it


def test_a_model_that_does_not_fit_its_manifest_fails_the_check_saying_so(tmp_path):
    model = policy_files(tmp_path, 'env = "Navigate-v0"\nn_rays = 8\n')
    verdict = check_head_on(tmp_path, model, 5.0).as_json()
    assert not verdict["passed"]
    assert (
        "takes observations of 22 numbers; Navigate-v0 with n_rays = 8 gives 14"
        in verdict["errors"][0]["message"]
    )


def test_a_file_that_is_not_a_model_fails_the_check_saying_so(tmp_path):
    (tmp_path / "policy.onnx").write_bytes(b"#!/bin/sh\nrm -rf /\n")
    (tmp_path / "policy.toml").write_text('env = "Navigate-v0"\n')
    verdict = check_head_on(tmp_path, tmp_path / "policy.onnx", 5.0).as_json()
    assert not verdict["passed"]
    assert "policy.onnx is not an ONNX model onnxruntime can load" in verdict["errors"][0]["message"]
