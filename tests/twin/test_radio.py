"""The simulated radio: pacing, latency, loss, battery replies, stop-all."""

from __future__ import annotations

import numpy as np
import pytest

from stack.messages import Delivery, WheelCommand
from stack.runtime.backend import Camera, Clock, Radio
from twin.backend import TwinBackend

ROBOTS = [
    {"id": rid, "start_xy_m": [0.2 + 0.2 * k, 0.4], "start_heading_deg": 90.0}
    for k, rid in enumerate((1, 2, 3, 4))
]


def backend_with(make_config, seed=0, **radio):
    config = make_config(robots=ROBOTS, radio=radio, robot={"firmware_watchdog_s": 100.0})
    return TwinBackend(config, seed=seed)


def arrival_steps(backend, robot_ids, horizon_s=0.2):
    """First physics time at which each robot's wheel setpoint is non-zero."""
    world = backend.world
    seen: dict[int, float] = {}
    while world.time_s < horizon_s and len(seen) < len(robot_ids):
        backend.advance_to(world.time_s + world.step_s)
        for rid in robot_ids:
            if rid not in seen and world.wheel_target_rpm[world.index(rid), 0] != 0:
                seen[rid] = world.time_s
    return seen


def test_the_twin_implements_the_backend_interfaces(make_config):
    backend = backend_with(make_config)
    assert isinstance(backend.camera, Camera)
    assert isinstance(backend.radio, Radio)
    assert isinstance(backend.clock, Clock)


def test_frames_go_out_one_after_another_with_the_configured_spacing(make_config):
    backend = backend_with(make_config, frame_spacing_s=0.010, latency_s=0.0, latency_jitter_s=0.0)
    backend.radio.send_wheels([WheelCommand(rid, 50.0, 50.0) for rid in (1, 2, 3, 4)])
    seen = arrival_steps(backend, [1, 2, 3, 4])
    step = backend.world.step_s
    for k, rid in enumerate((1, 2, 3, 4)):
        # delivered on the first physics step at or after k * 10 ms
        assert 0.010 * k <= seen[rid] < 0.010 * k + step + 1e-12


def test_latency_is_the_configured_delay_plus_jitter(make_config):
    backend = backend_with(make_config, seed=5, frame_spacing_s=0.0, latency_s=0.030, latency_jitter_s=0.020)
    sent_s, delays = [], []
    for _ in range(400):
        sent_s.append(backend.clock.now())
        backend.radio.send_wheels([WheelCommand(1, 10.0, 10.0)])
        backend.clock.sleep_until(backend.clock.now() + 0.1)
    statuses = backend.radio.poll().statuses
    assert len(statuses) == 400
    delays = np.array([s.t_s for s in statuses]) - np.array(sent_s)
    assert delays.min() >= 0.030 and delays.max() <= 0.050
    assert delays.mean() == pytest.approx(0.040, abs=0.002)  # 30 ms + half of 20 ms


def test_lost_frames_come_out_at_the_configured_rate_and_never_reach_the_robot(make_config):
    backend = backend_with(make_config, seed=11, loss_prob=0.2, frame_spacing_s=0.001)
    world = backend.world
    delivered = 0
    for k in range(2000):
        rpm = float(k % 7 + 1)
        backend.radio.send_wheels([WheelCommand(2, rpm, rpm)])
        backend.clock.sleep_until(backend.clock.now() + 0.01)
        delivered += world.wheel_target_rpm[world.index(2), 0] == rpm
    statuses = backend.radio.poll().statuses
    lost = sum(s.status is Delivery.LOST for s in statuses)
    assert len(statuses) == 2000
    assert lost / 2000 == pytest.approx(0.2, abs=0.03)
    # a lost frame leaves the previous setpoint in place
    assert delivered == 2000 - lost
    assert backend.radio.frames_lost == lost


def test_battery_replies_follow_the_discharge_model(make_config):
    backend = backend_with(make_config)
    backend.radio.send_wheels([WheelCommand(3, 150.0, 150.0)])
    backend.clock.sleep_until(60.0)  # a minute at full speed (watchdog off)
    backend.radio.request_battery(3)
    backend.radio.request_battery(1)
    backend.clock.sleep_until(60.1)
    readings = {r.robot_id: r for r in backend.radio.poll().batteries}
    battery = backend.config.robot.battery
    capacity_as = battery.capacity_mah * 3.6
    idle = battery.idle_current_a * 60.0 / capacity_as
    driving = (battery.idle_current_a + 2 * battery.motor_current_a) * 60.0 / capacity_as
    span = battery.full_v - battery.empty_v
    assert readings[1].volts == pytest.approx(battery.full_v - span * idle, abs=2e-3)
    assert readings[3].volts == pytest.approx(battery.full_v - span * driving, abs=2e-3)
    assert readings[3].percent(battery.empty_v, battery.full_v) < 100.0


def test_stop_all_overtakes_queued_frames(make_config):
    backend = backend_with(make_config, frame_spacing_s=0.05)
    backend.radio.send_wheels([WheelCommand(rid, 80.0, 80.0) for rid in (1, 2, 3, 4)] * 3)
    backend.clock.sleep_until(0.06)  # two frames are out, ten wait
    backend.radio.stop_all()
    backend.clock.sleep_until(1.0)
    assert np.all(backend.world.wheel_target_rpm == 0.0)
    statuses = backend.radio.poll().statuses
    assert len(statuses) == 2 + 4  # the two sent before, then four stops


def test_a_stop_is_never_overtaken_by_the_frame_already_on_the_air(make_config):
    """A frame on the air keeps its slot: the stop goes out after it, so the older command
    can never arrive after the stop (the latency jitter would let it, otherwise)."""
    for seed in range(20):
        backend = backend_with(make_config, seed=seed, latency_s=0.001, latency_jitter_s=0.008)
        backend.radio.send_wheels([WheelCommand(rid, 80.0, 80.0) for rid in (1, 2, 3, 4)])
        backend.radio.stop_all()  # at the same instant: robot 1's frame has just gone on the air
        backend.clock.sleep_until(0.5)
        assert np.all(backend.world.wheel_target_rpm == 0.0), seed


def test_unknown_robot_is_refused_by_name(make_config):
    backend = backend_with(make_config)
    with pytest.raises(KeyError, match="no robot with id 9"):
        backend.radio.send_wheels([WheelCommand(9, 1.0, 1.0)])


def test_camera_delivers_frames_at_its_rate_and_drops_some(make_config):
    config = make_config(robots=ROBOTS, backend={"twin": {"effects": {"drop_prob": 0.25}}})
    backend = TwinBackend(config, seed=2)
    frames = [backend.camera.read() for _ in range(400)]
    kept = [f for f in frames if f is not None]
    assert len(kept) / 400 == pytest.approx(0.75, abs=0.06)
    assert backend.camera.dropped == 400 - len(kept)
    assert all(f.t_s == pytest.approx(f.index / 30.0) for f in kept)
    assert kept[0].image.shape == (720, 1280)
    assert backend.clock.now() == pytest.approx(399 / 30.0)
