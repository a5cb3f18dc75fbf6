"""Each robot's command delay from the radio's delivery statuses: against hand-made statuses
and against the twin's coordinator, whose round of frames the delays must show."""

from __future__ import annotations

import numpy as np
import pytest

from stack.messages import Delivery, DeliveryStatus
from stack.runtime.radio_delays import FORGET_S, SMOOTHING, RadioDelays


def status(robot_id: int, seq: int, t_s: float, delivered: bool = True) -> DeliveryStatus:
    return DeliveryStatus(robot_id, seq, Delivery.SUCCESS if delivered else Delivery.LOST, t_s)


def test_a_delivery_moves_its_robot_s_mean_towards_its_delay():
    delays = RadioDelays([3, 7], initial_s=0.005)
    delays.sent(1.0, [3, 7], [10, 11])
    delays.delivered([status(3, 10, 1.045), status(7, 11, 1.2, delivered=False)])
    assert delays.mean_s == pytest.approx([0.005 + SMOOTHING * 0.040, 0.005])  # a lost frame tells nothing


def test_a_frame_that_took_a_newer_command_is_timed_from_the_newer():
    # a frame still waiting for the air takes the next wish under its own seq
    delays = RadioDelays([1], initial_s=0.0)
    delays.sent(1.0, [1], [5])
    delays.sent(1.033, [1], [5])
    delays.delivered([status(1, 5, 1.043), status(1, 99, 1.05)])  # and an unknown seq is ignored
    assert delays.mean_s[0] == pytest.approx(SMOOTHING * 0.010)


def test_commands_never_answered_are_forgotten():
    delays = RadioDelays([1], initial_s=0.0)
    for k in range(2000):
        delays.sent(0.01 * k, [1], [k])
    assert min(t for _, t in delays._sent.values()) >= 0.01 * 1999 - FORGET_S
    assert len(delays._sent) <= FORGET_S / 0.01 + 1


def test_on_the_twin_the_delays_are_the_radio_s_round_of_frames(twin_mission):
    from stack.config import load_config

    config = load_config("four_robots")
    _, mission = twin_mission(config)
    mission.survey()
    mission.commands.plan_all()
    mission.commands.start_all()
    mission.run(5.0)
    radio = config.radio
    mean = mission._pose_views.radio_delays.mean_s
    # four frames 10 ms apart a 33-ms tick: each command waits for those before it, then the
    # radio's latency; none waits longer than a round
    assert np.all(mean >= radio.latency_s)
    assert np.all(mean <= radio.latency_s + radio.latency_jitter_s + 4 * radio.frame_spacing_s)
    assert mean.max() - mean.min() > radio.frame_spacing_s / 2
