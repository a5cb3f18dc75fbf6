"""Tracking mode over a twin drive: same poses as from scratch, lost robots, continuous headings."""

from __future__ import annotations

import cv2
import numpy as np

from stack.config import load_config
from stack.markers import robot_marker_corners
from stack.perception.pipeline import Perception
from stack.runtime.messages import Frame, WheelCommand
from twin.backend import TwinBackend

CONFIG = load_config("four_robots")


def drive(seconds, commands):
    backend = TwinBackend(CONFIG, seed=0)
    frames = []
    while backend.clock.now() < seconds:
        frame = backend.camera.read()
        backend.radio.send_wheels(commands)
        frames.append((frame, backend.truth()))
    return frames


def test_tracking_reports_what_a_full_search_reports():
    frames = drive(2.0, [WheelCommand(i, 60.0 + 10 * i, 70.0) for i in (1, 2, 3, 4)])
    tracking = Perception(CONFIG, track=True)
    for frame, truth in frames:
        tracked = tracking.process(frame, obstacles=False)
        scratch = Perception(CONFIG).process(frame, obstacles=False)
        assert set(tracked.robots) == {1, 2, 3, 4}
        for rid, pose in tracked.robots.items():
            # the same markers, refined from rough corners found in a window or in the
            # whole frame: equal to within the refinement's own accuracy
            assert abs(pose.x_m - scratch.robots[rid].x_m) < 1e-4
            assert abs(np.degrees(pose.heading_rad - scratch.robots[rid].heading_rad)) < 0.1
        for k, rid in enumerate((1, 2, 3, 4)):
            pose = tracked.robots[rid]
            assert np.hypot(pose.x_m - truth[k, 0], pose.y_m - truth[k, 1]) < 5e-4
            assert abs(np.degrees(np.angle(np.exp(1j * (pose.heading_rad - truth[k, 2]))))) < 0.3


def test_a_robot_out_of_sight_is_reported_lost_then_found_again():
    frames = drive(2.0, [WheelCommand(i, 40.0, 40.0) for i in (1, 2, 3, 4)])
    perception = Perception(CONFIG, track=True)
    lost_at = None
    found_again = None
    for k, (frame, truth) in enumerate(frames):
        image = frame.image.copy()
        hidden = 10 <= k < 40  # robot 2 covered for one second
        if hidden:
            corners = robot_marker_corners(*truth[1], 0.06)
            px = perception.calibration.to_pixels(corners)
            cv2.fillPoly(image, [np.round(px).astype(np.int32)], CONFIG.look.table)
        observation = perception.process(Frame(image, frame.t_s, frame.index), obstacles=False)
        if hidden:
            assert 2 not in observation.robots
            if 2 in observation.lost and lost_at is None:
                lost_at = frame.t_s
        elif k >= 40 and found_again is None and 2 in observation.robots:
            found_again = k
            assert 2 not in observation.lost
    # lost once unseen for longer than lost_after_s (last seen at frame 9)
    # a lost robot is looked for by the periodic whole-frame search
    assert found_again is not None and found_again - 40 <= CONFIG.perception.full_search_every
    assert lost_at is not None
    assert (
        CONFIG.perception.lost_after_s
        < lost_at - frames[9][0].t_s
        <= CONFIG.perception.lost_after_s + 1 / 30 + 1e-9
    )


def test_headings_stay_continuous_across_plus_minus_pi():
    frames = drive(3.0, [WheelCommand(1, -60.0, 60.0)])  # robot 1 spins left in place
    perception = Perception(CONFIG, track=True)
    unwrapped = [perception.process(f, obstacles=False).robots[1].heading_unwrapped_rad for f, _ in frames]
    steps = np.diff(unwrapped)
    assert np.all(steps > -1e-3) and steps.max() < 0.5  # no jump of 2 pi
    assert unwrapped[-1] - unwrapped[0] > 2 * np.pi  # more than a full turn, passing +-pi
