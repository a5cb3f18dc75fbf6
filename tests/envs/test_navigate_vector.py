"""Navigate as one vector environment: step for step what gymnasium's own vector environment
of Navigate environments gives, its make_vec entry, its figures and its refusals."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import envs
from envs.navigate import NavigateEnv
from envs.navigate_vector import NavigateVectorEnv


@pytest.mark.parametrize("random_obstacles", [0, 6])
def test_every_step_is_what_a_stack_of_navigate_environments_gives(random_obstacles):
    """Same seeds, same actions: the same observations and ends, bit for bit, and rewards to
    1e-12 (a table's x in the shared space rounds its robot's distances apart in the last
    bits), across many episodes each (time running out, contacts, new obstacles and
    starts): the tables side by side in one space change nothing of any robot's physics."""
    kwargs = {"random_obstacles": random_obstacles, "random_start_goal": True, "time_limit_s": 3.0}
    vector = NavigateVectorEnv(4, **kwargs)
    stack = gym.vector.SyncVectorEnv([lambda: NavigateEnv(**kwargs) for _ in range(4)])
    ours, _ = vector.reset(seed=7)
    theirs, _ = stack.reset(seed=7)
    np.testing.assert_array_equal(ours, theirs)
    rng = np.random.default_rng(0)
    ends = contacts = 0
    labels = len(vector.world.contacts._parts)
    for _ in range(800):
        actions = rng.uniform([0.3, -1], [1, 1], (4, 2)).astype(np.float32)  # on, and into things
        ours, our_reward, our_end, our_cut, info = vector.step(actions)
        theirs, their_reward, their_end, their_cut, _ = stack.step(actions)
        np.testing.assert_array_equal(ours, theirs)
        np.testing.assert_allclose(our_reward, their_reward, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(our_end, their_end)
        np.testing.assert_array_equal(our_cut, their_cut)
        ends += int(our_end.sum() + our_cut.sum())
        contacts += int((our_end & ~info["is_success"]).sum())
    assert contacts >= 3 and ends - contacts >= 3, (ends, contacts)  # touches, and time running out
    assert len(vector.world.contacts._parts) == labels  # replaced obstacles leave no labels behind


def test_make_vec_builds_it_and_the_spaces_are_navigates_batched():
    vector = gym.make_vec(envs.ENV_ID, num_envs=3, vectorization_mode="vector_entry_point", n_rays=8)
    assert isinstance(vector.unwrapped, NavigateVectorEnv)
    single = NavigateEnv(n_rays=8)
    assert vector.single_observation_space == single.observation_space
    assert vector.observation_space.shape == (3, 6 + 8) and vector.action_space.shape == (3, 2)
    obs, info = vector.reset(seed=0)
    assert vector.observation_space.contains(obs) and info["t_s"].tolist() == [0.0, 0.0, 0.0]


def test_an_ended_episode_carries_its_figures_and_restarts_on_the_next_step():
    """The figures of a sub-environment's episode are those the Navigate environment gives,
    and on the next step it stands at its new start, its reward 0, its time 0."""
    vector = NavigateVectorEnv(2, time_limit_s=0.5)
    single = NavigateEnv(time_limit_s=0.5)
    vector.reset(seed=[3, 4])
    single.reset(seed=4)
    actions = np.tile([[0.5, 0.2]], (2, 1)).astype(np.float32)
    for _ in range(100):
        _, _, _, cut, info = vector.step(actions)
        _, _, _, single_cut, single_info = single.step(actions[1])
        if cut.any():
            break
    assert cut.all() and single_cut
    assert info["_figures"].all()
    for key, value in single_info["figures"].items():
        assert info["figures"][key][1] == pytest.approx(value), key
    obs, reward, end, cut, info = vector.step(actions)
    start, _ = NavigateEnv(time_limit_s=0.5).reset(seed=4)
    np.testing.assert_array_equal(obs[1], start)  # the fixed scenario: its start again
    assert reward.tolist() == [0.0, 0.0] and not end.any() and not cut.any()
    assert info["t_s"].tolist() == [0.0, 0.0]


def test_bad_arguments_are_refused_by_name():
    with pytest.raises(ValueError, match="num_envs must be at least 1, got 0"):
        NavigateVectorEnv(0)
    with pytest.raises(ValueError, match="state observations"):
        NavigateVectorEnv(2, observation="camera")
    with pytest.raises(ValueError, match="observation must be one of"):
        NavigateVectorEnv(2, observation="lidar")
    vector = NavigateVectorEnv(2)
    with pytest.raises(RuntimeError, match="call reset"):
        vector.step(np.zeros((2, 2)))
    with pytest.raises(ValueError, match="the scenario is the constructor's"):
        vector.reset(options={"scenario": "maze"})
    with pytest.raises(ValueError, match="unknown option 'gravity'"):
        vector.reset(options={"gravity": 9.81})
    with pytest.raises(ValueError, match="3 seeds for 2 sub-environments"):
        vector.reset(seed=[1, 2, 3])
