"""The twin's timing chain: which exposures reach the stack, and when, on the simulated clock."""

from __future__ import annotations

import math

import numpy as np
import pytest

from twin.backend import TwinBackend

ROBOT = {"id": 1, "start_xy_m": [0.3, 0.4], "start_heading_deg": 0.0}


def backend(make_config, **timing):
    config = make_config(robots=[ROBOT], timing=timing, robot={"firmware_watchdog_s": 60.0})
    return TwinBackend(config, seed=0)


def test_by_default_every_frame_arrives_at_its_own_exposure(make_config):
    twin = backend(make_config)
    frames = [twin.camera.read() for _ in range(5)]
    assert [f.index for f in frames] == [0, 1, 2, 3, 4]
    assert [f.t_s for f in frames] == pytest.approx([k / 30 for k in range(5)])
    assert twin.world.time_s == pytest.approx(4 / 30)


def test_a_latency_delays_the_frame_not_what_it_shows(make_config):
    twin = backend(make_config, pose_latency_s=0.05)
    twin.world.command_wheels(1, 100.0, 100.0)
    frames = [twin.camera.read() for _ in range(6)]
    assert [f.t_s for f in frames] == pytest.approx([k / 30 for k in range(6)])
    assert twin.world.time_s == pytest.approx(5 / 30 + 0.05, abs=twin.world.step_s)
    # the truth feed likewise (its first exposure: the first frame after it is made, at
    # 0.217 s): the poses of the exposure, not of the delivery
    t_s, poses = twin.truth_feed.read()
    assert t_s == pytest.approx(7 / 30)
    assert twin.world.time_s >= t_s + 0.05 - 1e-9
    assert poses[0, 0] < twin.truth()[0, 0] - 0.05 * 0.04, "the robot drove on meanwhile"


def test_a_latency_longer_than_the_frames_kept_loses_no_frame(make_config):
    # 0.4 s is 12 frames on their way at once, more than the delivered frames a reader keeps
    twin = backend(make_config, pose_latency_s=0.4)
    frames = [twin.camera.read() for _ in range(20)]
    assert [f.index for f in frames] == list(range(20))
    assert twin.world.time_s == pytest.approx(19 / 30 + 0.4, abs=twin.world.step_s)


def test_at_a_perception_rate_the_newest_frame_is_perceived(make_config):
    twin = backend(make_config, perception_rate_hz=23.0)
    frames = [twin.camera.read() for _ in range(47)]
    indices = [f.index for f in frames]
    assert len(set(indices)) == len(indices), "no frame twice"
    assert all(i == math.floor(j * 30 / 23 + 1e-9) for j, i in enumerate(indices))
    assert (frames[-1].t_s - frames[0].t_s) / 46 == pytest.approx(1 / 23, rel=0.03)


def test_poll_gives_what_has_arrived_and_never_waits(make_config):
    twin = backend(make_config, pose_latency_s=0.05)
    assert twin.camera.poll() is None and twin.world.time_s == 0.0
    twin.clock.sleep_until(0.04)
    assert twin.camera.poll() is None
    twin.clock.sleep_until(0.2)
    newest = twin.camera.poll()
    assert newest is not None and newest.index == 4, "frames 0-3 are superseded by frame 4 (exposed 0.133 s)"
    assert twin.camera.poll() is None
    assert twin.world.time_s == pytest.approx(0.2, abs=twin.world.step_s)


def test_the_same_seed_gives_the_same_frames(make_config):
    one, two = (backend(make_config, pose_latency_s=0.03, perception_rate_hz=20.0) for _ in range(2))
    for _ in range(4):
        a, b = one.camera.read(), two.camera.read()
        assert a.t_s == b.t_s and np.array_equal(a.image, b.image)
