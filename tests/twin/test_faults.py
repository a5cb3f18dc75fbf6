"""Injected faults: drawn per seed, windows on the simulated clock, and each one reaching the
twin's camera, radio and motors as it should."""

from __future__ import annotations

import numpy as np
import pytest

from stack.config import ConfigError, load_config
from stack.messages import WheelCommand
from stack.perception.detector import MarkerDetector
from twin.backend import TwinBackend
from twin.faults import EpisodeFaults, WindowProcess
from twin.settings import FaultConfig, twin_settings

ROBOTS = [
    {"id": 1, "start_xy_m": [0.3, 0.4], "start_heading_deg": 0.0},
    {"id": 2, "start_xy_m": [0.9, 0.4], "start_heading_deg": 180.0},
]


def faulted(make_config, seed=0, robot=None, **faults):
    config = make_config(
        robots=ROBOTS,
        backend={"twin": {"faults": faults}},
        robot={"firmware_watchdog_s": 100.0, **(robot or {})},
    )
    return TwinBackend(config, seed=seed)


def test_windows_come_at_the_rate_asked_last_as_long_as_drawn_and_never_overlap():
    process = WindowProcess(rate_per_s=0.5, span_s=(0.2, 0.6), rng=np.random.default_rng(1))
    for t in np.arange(0.0, 4000.0, 0.05):
        process.at(t)
    windows = process.opened
    assert len(windows) == pytest.approx(4000 / (1 / 0.5 + 0.4), rel=0.05), "a gap of 1/rate, then a window"
    lengths = np.array([w.end_s - w.start_s for w in windows])
    assert lengths.min() >= 0.2 and lengths.max() <= 0.6
    assert all(a.end_s <= b.start_s for a, b in zip(windows, windows[1:], strict=False))


def test_a_window_covers_exactly_its_interval():
    process = WindowProcess(rate_per_s=1.0, span_s=(0.5, 0.5), rng=np.random.default_rng(2))
    process.at(100.0)
    first = process.opened[0]
    replay = WindowProcess(rate_per_s=1.0, span_s=(0.5, 0.5), rng=np.random.default_rng(2))
    assert replay.at(first.start_s - 1e-9) is None
    assert replay.at(first.start_s) == first
    assert replay.at(first.end_s - 1e-9) == first
    assert replay.at(first.end_s) is None


def test_an_episode_s_faults_follow_its_seed_alone():
    profile = twin_settings(load_config("four_robots", faults="default")).faults
    a, b, c = (EpisodeFaults(profile, [1, 2, 3, 4], seed) for seed in (7, 7, 8))
    for e in (a, b, c):
        e.windows(300.0)
    assert a.battery_sag == b.battery_sag and a.radio_loss_prob == b.radio_loss_prob
    assert a.windows(300.0) == b.windows(300.0)
    assert a.windows(300.0) != c.windows(300.0)
    assert 0.0 <= a.radio_loss_prob <= 0.2 and all(0.0 <= s <= 0.3 for s in a.battery_sag.values())


def test_radio_loss_and_slip_replace_the_config_s_only_when_the_profile_sets_them(make_config):
    config = make_config(robots=ROBOTS, radio={"loss_prob": 0.05}, robot={"wheel_slip": 0.1})
    untouched = EpisodeFaults(FaultConfig(stalls_per_min=1.0), [1, 2], 0).apply(config)
    assert (untouched.radio.loss_prob, untouched.robot.wheel_slip) == (0.05, 0.1)
    set_ = EpisodeFaults(FaultConfig(radio_loss_prob=(0.15, 0.15), wheel_slip=(0.3, 0.3)), [1, 2], 0)
    applied = set_.apply(config)
    assert applied.radio.loss_prob == pytest.approx(0.15) and applied.robot.wheel_slip == pytest.approx(0.3)


@pytest.mark.parametrize(
    ("faults", "message"),
    [
        ({"stall_s": [0.8, 0.2]}, "faults.stall_s: a range [low, high] with low 0.8 above high 0.2"),
        (
            {"radio_loss_prob": [0.0, 0.6]},
            "faults.radio_loss_prob: a range [low, high] with high 0.6 above 0.5",
        ),
        ({"stalls_per_min": -1.0}, "backend.twin.faults.stalls_per_min"),
        ({"stall_time": [0.1, 0.2]}, "backend.twin.faults.stall_time"),
    ],
)
def test_a_bad_fault_profile_is_one_line_naming_its_key(make_config, faults, message):
    with pytest.raises(ConfigError, match=message.replace("[", r"\[").replace("]", r"\]")):
        make_config(robots=ROBOTS, backend={"twin": {"faults": faults}})


def test_a_fault_profile_is_found_by_name_and_sets_only_faults(tmp_path):
    with pytest.raises(ConfigError, match="unknown fault profile 'nope'; known: default, harsh, none"):
        load_config("four_robots", faults="nope")
    wider = tmp_path / "wider.toml"
    wider.write_text("[backend.twin.faults]\nstalls_per_min = 1.0\n[radio]\nloss_prob = 0.1\n")
    with pytest.raises(ConfigError, match="a fault profile sets \\[backend.twin.faults\\] only, not radio"):
        load_config("four_robots", faults=wider)
    assert twin_settings(load_config("four_robots", faults="none")).faults == FaultConfig()


def test_a_stall_delivers_no_frame_for_as_long_as_it_lasts(make_config):
    twin = faulted(make_config, stalls_per_min=6.0, stall_s=(0.5, 0.5))
    frames = []
    for _ in range(30 * 60):
        frame = twin.camera.read()
        frames.append((twin.world.time_s, frame))  # no latency: delivered at its exposure
    stalls = twin.faults.windows(twin.world.time_s)["stall"]
    assert len(stalls) >= 2
    for t, frame in frames:
        inside = any(w.covers(t) for w in stalls)
        assert (frame is None) == inside, f"frame at {t:.3f} s"
    assert twin.faults.frames_stalled == sum(frame is None for _, frame in frames)


def test_an_occluded_robot_s_marker_is_not_in_the_frame(make_config):
    twin = faulted(make_config, occlusions_per_min=20.0, occlusion_s=(1.0, 1.0))
    detector = MarkerDetector(twin.config.markers)
    seen_hidden = seen_shown = 0
    for _ in range(30 * 20):
        frame = twin.camera.read()
        hidden = twin.faults.hidden(frame.t_s)
        found = set(detector.detect(frame.image))
        assert not (found & hidden), f"robots {found & hidden} hidden at {frame.t_s:.3f} s"
        assert found >= {1, 2} - hidden
        seen_hidden += bool(hidden)
        seen_shown += not hidden
    assert seen_hidden > 30 and seen_shown > 30


def test_a_latency_spike_delays_frames_by_its_extra_and_keeps_their_order(make_config):
    twin = faulted(make_config, latency_spikes_per_min=30.0, latency_spike_s=(0.5, 0.5))
    spikes = twin.faults.windows(30.0)["latency_spike"]
    spike = spikes[1]
    twin.advance_to(spike.start_s + 0.1)
    twin.radio.poll()
    twin.radio.send_wheels([WheelCommand(1, 30.0, 30.0)])
    sent = twin.world.time_s
    twin.advance_to(sent + 1.0)
    (status,) = twin.radio.poll().statuses
    late = status.t_s - sent
    config = twin.config.radio
    assert (
        spike.extra_s + config.latency_s <= late <= spike.extra_s + config.latency_s + config.latency_jitter_s
    )
    assert twin.world.wheel_target_rpm[0, 0] == pytest.approx(30.0)


def test_a_sagging_battery_turns_the_wheels_slower_and_reads_lower(make_config):
    twin = faulted(make_config, battery_sag=(0.25, 0.25))
    twin.radio.send_wheels([WheelCommand(1, 40.0, 40.0), WheelCommand(2, 40.0, 40.0)])
    twin.advance_to(0.1)
    assert twin.world.wheel_target_rpm[:, 0] == pytest.approx([30.0, 30.0])
    battery = twin.config.robot.battery
    volts = twin.world.battery.volts()
    full = battery.empty_v + (battery.full_v - battery.empty_v) * twin.world.battery.soc
    assert volts == pytest.approx(full - 0.25 * (battery.full_v - battery.empty_v))


def test_a_twin_without_faults_draws_none(make_config):
    twin = TwinBackend(make_config(robots=ROBOTS))
    assert twin.faults is None
