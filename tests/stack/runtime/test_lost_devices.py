"""A lost camera or coordinator ends the run within a second, in one line, every robot stopped;
a failing device's log lines are rate-limited."""

from __future__ import annotations

import logging

import numpy as np

from stack.runtime.rate_limit import RateLimitedLog, RateLimitFilter
from tests.conftest import build_config

ROBOT = [{"id": 1, "start_xy_m": [0.20, 0.40], "start_heading_deg": 0.0, "goal_xy_m": [1.00, 0.40]}]


class DeadCamera:
    """A camera that gives no frame any more: reading waits a frame period and gets nothing."""

    def __init__(self, clock, period_s: float) -> None:
        self.clock, self.period_s = clock, period_s

    def read(self):
        self.clock.sleep_until(self.clock.now() + self.period_s)
        return None

    def poll(self):
        return None


def started(twin_mission, feedback="camera"):
    config = build_config("four_robots", ROBOT, [], control={"pid": {"linear_speed_m_s": 0.04}})
    twin, mission = twin_mission(config, feedback=feedback)
    mission.survey()
    mission.commands.plan_all()
    mission.commands.start_all()
    return config, twin, mission


def test_a_camera_that_stops_ends_the_run_as_camera_lost_within_a_second(twin_mission, caplog):
    config, twin, mission = started(twin_mission)
    for _ in range(60):  # two seconds of driving
        mission.tick()
    assert np.any(twin.world.wheel_rpm != 0)
    mission._parts.source.camera = DeadCamera(mission.clock, 1 / 30)
    before = mission.clock.now()
    with caplog.at_level(logging.ERROR):
        report = mission.run(60.0)
    assert mission.clock.ended_by == "camera lost"
    assert report.lost["what"] == "camera" and "no frame for 1.0" in report.lost["why"]
    assert mission.clock.now() - before < config.safety.camera_timeout_s + 0.1
    lines = [r.getMessage() for r in caplog.records if "lost" in r.getMessage()]
    assert len(lines) == 1 and lines[0].startswith("camera lost at ")
    twin.advance_to(twin.world.time_s + 0.3)  # the stop's frames are on the air
    assert np.all(twin.world.wheel_target_rpm == 0)
    assert report.robots[1].state == "failed" and report.robots[1].reason == "camera lost"


def test_a_coordinator_that_goes_away_ends_the_run_as_coordinator_lost(twin_mission):
    _, twin, mission = started(twin_mission, feedback="truth")
    for _ in range(30):
        mission.tick()
    twin.radio.lost = lambda: "coordinator on /dev/ttyUSB0 lost: [Errno 5] Input/output error"
    report = mission.run(60.0)
    assert mission.clock.ended_by == "coordinator lost"
    assert report.lost == {
        "what": "coordinator",
        "t_s": report.lost["t_s"],
        "why": "coordinator on /dev/ttyUSB0 lost: [Errno 5] Input/output error",
    }
    assert report.duration_s < 0.1, "the first iteration that sees the loss ends the run"


class FakeClock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def test_one_line_per_cause_per_second_with_a_count(caplog):
    clock = FakeClock()
    limited = RateLimitedLog(logging.getLogger("test.limited"), clock=clock)
    with caplog.at_level(logging.WARNING, logger="test.limited"):
        for k in range(3000):  # three seconds of a port failing every millisecond
            clock.t = k * 0.001
            limited.warning("port", "port error %d", k)
            if k % 1000 == 500:
                limited.warning("payload", "bad payload")
    messages = [r.getMessage() for r in caplog.records]
    assert messages == [
        "port error 0",
        "bad payload",
        "port error 1000 (and 999 more like it in the last 1 s)",
        "bad payload",
        "port error 2000 (and 999 more like it in the last 1 s)",
        "bad payload",
    ]
    assert limited.counts == {"port": 3000, "payload": 3}


def test_a_library_logger_is_limited_too(caplog):
    clock = FakeClock()
    seen = []
    logger = logging.getLogger("test.library")
    limit = RateLimitFilter(clock=clock, on_record=lambda r: seen.append(r.getMessage()))
    logger.addFilter(limit)
    try:
        with caplog.at_level(logging.WARNING, logger="test.library"):
            for k in range(500):
                clock.t = k * 0.004
                logger.warning("Serial exception while reading: %s", "gone")
    finally:
        logger.removeFilter(limit)
    assert len(seen) == 500
    assert [r.getMessage() for r in caplog.records] == [
        "Serial exception while reading: gone",
        "Serial exception while reading: gone (and 249 more like it in the last 1 s)",
    ]
