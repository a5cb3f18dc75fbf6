"""Tracking mode: markers followed as accurately as a search finds them, never taken for
one another; lost robots; continuous headings."""

from __future__ import annotations

import cv2
import numpy as np

from stack.config import load_config
from stack.geometry import wrap_angle
from stack.markers import robot_marker_corners
from stack.messages import Frame, WheelCommand
from stack.perception.pipeline import Perception
from twin.backend import TwinBackend
from twin.renderer import SyntheticCamera
from twin.settings import twin_settings

CONFIG = load_config("four_robots")


def drive(seconds, commands):
    backend = TwinBackend(CONFIG, seed=0)
    frames = []
    while backend.clock.now() < seconds:
        frame = backend.camera.read()
        backend.radio.send_wheels(commands)
        frames.append((frame, backend.truth()))
    return frames


def trajectory(n, speed_m_s=0.06, turn_rad_s=1.2, fps=30.0):
    """n frames of the four robots driving arcs from their starts, with the poses drawn."""
    ids = [r.id for r in CONFIG.scenario.robots]
    camera = SyntheticCamera(CONFIG, ids)
    pose = np.array([[*r.start_xy_m, 0.5 * k] for k, r in enumerate(CONFIG.scenario.robots)])
    turn = turn_rad_s * np.array([1.0, -1.0, 0.5, -0.5])
    out = []
    for k in range(n):
        out.append((Frame(camera.render(pose), k / fps, k), pose.copy()))
        pose[:, 0] += speed_m_s / fps * np.cos(pose[:, 2])
        pose[:, 1] += speed_m_s / fps * np.sin(pose[:, 2])
        pose[:, 2] += turn / fps
    return out


def errors(observation, truth):
    """Position [mm] and heading [deg] errors of robots 1..4 against their true poses."""
    out = []
    for k, rid in enumerate((1, 2, 3, 4)):
        pose = observation.robots[rid]
        out.append(
            (
                np.hypot(pose.x_m - truth[k, 0], pose.y_m - truth[k, 1]) * 1e3,
                abs(np.degrees(wrap_angle(pose.heading_rad - truth[k, 2]))),
            )
        )
    return out


def test_tracking_follows_every_marker_as_accurately_as_a_full_search():
    tracking = Perception(CONFIG, track=True)
    tracked, searched = [], []
    for frame, truth in trajectory(60):
        tracked += errors(tracking.process(frame, obstacles=False), truth)
        searched += errors(Perception(CONFIG).process(frame, obstacles=False), truth)
    tracked_mm, tracked_deg = np.array(tracked).T
    searched_mm, searched_deg = np.array(searched).T
    assert tracked_mm.max() < 0.1 and tracked_deg.max() < 0.3
    assert np.mean(tracked_mm) <= 1.2 * np.mean(searched_mm) + 0.005
    assert np.mean(tracked_deg) <= 1.2 * np.mean(searched_deg) + 0.01
    # every frame but the periodic full searches (and the first two, before a
    # velocity is known) follows all four markers without searching
    searches = 60 // CONFIG.perception.full_search_every + 1
    assert tracking.tracker.followed >= 4 * (60 - searches - 2)


def test_robots_that_swap_places_are_not_followed_as_each_other():
    """At robot 1's predicted corners lies robot 2's marker, edges and all: only its
    cells tell them apart, and the search then finds both where they are."""
    frames = trajectory(6, speed_m_s=0.0, turn_rad_s=0.0)
    tracking = Perception(CONFIG, track=True)
    for frame, _ in frames[1:]:
        tracking.process(frame, obstacles=False)
    ids = [r.id for r in CONFIG.scenario.robots]
    swapped = frames[0][1].copy()
    swapped[[0, 1]] = swapped[[1, 0]]
    image = SyntheticCamera(CONFIG, ids).render(swapped)
    followed = tracking.tracker.followed
    observation = tracking.process(Frame(image, 6 / 30, 6), obstacles=False)
    assert tracking.tracker.followed - followed == 2  # robots 3 and 4
    for mm, deg in errors(observation, swapped):
        assert mm < 0.1 and deg < 0.3


def test_a_robot_that_jumps_further_than_predicted_is_found_by_the_search():
    frames = trajectory(5, speed_m_s=0.0, turn_rad_s=0.0)
    tracking = Perception(CONFIG, track=True)
    for frame, _ in frames[1:]:
        tracking.process(frame, obstacles=False)
    moved = frames[0][1].copy()
    moved[2] += (0.02, -0.01, 0.4)  # 16 px and 23 degrees in one frame
    image = SyntheticCamera(CONFIG, [r.id for r in CONFIG.scenario.robots]).render(moved)
    followed = tracking.tracker.followed
    observation = tracking.process(Frame(image, 5 / 30, 5), obstacles=False)
    assert tracking.tracker.followed - followed == 3
    for mm, deg in errors(observation, moved):
        assert mm < 0.1 and deg < 0.3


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
            cv2.fillPoly(image, [np.round(px).astype(np.int32)], twin_settings(CONFIG).look.table)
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


def test_a_hidden_marker_is_looked_for_only_where_it_could_have_driven():
    """Robot 2 covered for 10 frames (under ``lost_after_s``) while driving: between the
    periodic full searches both readers look only in windows around its last sighting,
    grown by its top speed, and it is found the frame it shows again."""
    frames = drive(1.0, [WheelCommand(i, 60.0, 60.0) for i in (1, 2, 3, 4)])
    perception = Perception(CONFIG, track=True)
    searched: list[tuple[int, object]] = []
    for name in ("detect", "detect_robust"):
        reader = getattr(perception.detector, name)

        def spy(gray, windows=None, reader=reader):
            searched.append((perception._frames, windows))
            return reader(gray, windows)

        setattr(perception.detector, name, spy)
    every = CONFIG.perception.full_search_every
    widths = [0]
    for k, (frame, truth) in enumerate(frames[:25]):
        image = frame.image.copy()
        if 10 <= k < 20:
            corners = robot_marker_corners(*truth[1], 0.06)
            px = perception.calibration.to_pixels(corners)
            cv2.fillPoly(image, [np.round(px).astype(np.int32)], twin_settings(CONFIG).look.table)
        searched.clear()
        observation = perception.process(Frame(image, frame.t_s, frame.index), obstacles=False)
        if 10 <= k < 20:
            assert 2 not in observation.robots and 2 not in observation.lost
            assert k % every == 0 or searched, "the hidden robot is looked for"
            if k % every:
                (x, y) = perception.calibration.to_pixels(np.array([truth[1][:2]]))[0]
                for _, windows in searched:
                    assert windows is not None and len(windows) == 1  # robot 2's alone
                    x0, y0, x1, y1 = windows[0]
                    assert x0 < x < x1 and y0 < y < y1  # where it has driven to
                    assert (x1 - x0) * (y1 - y0) < 0.15 * image.shape[0] * image.shape[1]
                    assert x1 - x0 > widths[-1]  # growing with the time it has been hidden
                widths.append(x1 - x0)
        if k == 20:
            assert 2 in observation.robots  # found again at once, in its window


def test_a_marker_read_across_a_windows_edge_or_out_of_size_is_not_taken():
    """A window's edge cuts the markers beside it, and a reader can take a cut marker for
    another (a soak's hidden robot was read so, in another robot's window, 29 by 20 px,
    across the window's edge, and driven): what the readers give in windows counts only
    whole, clear of the edges where the window cuts the frame, and of its last size."""
    frames = drive(1.0, [WheelCommand(i, 40.0, 40.0) for i in (1, 2, 3, 4)])
    every = CONFIG.perception.full_search_every
    for case in ("whole", "across the edge", "out of size"):
        perception = Perception(CONFIG, track=True)
        reader = perception.detector.detect

        def misread(gray, windows=None, reader=reader, case=case, perception=perception):
            found = reader(gray, windows)
            if windows is None or not windows:
                return found
            x0, y0, x1, y1 = windows[0]
            side = float(np.linalg.norm(np.diff(perception.tracker.last[2].corners[:2], axis=0)))
            left = {"whole": x0 + 10.0, "across the edge": x0 - 1.0, "out of size": x0 + 10.0}[case]
            wide = side * (1.5 if case == "out of size" else 1.0)
            top = (y0 + y1) / 2
            square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
            found[2] = np.array([left, top]) + wide * square
            return found

        perception.detector.detect = misread
        for k, (frame, truth) in enumerate(frames[:14]):
            image = frame.image.copy()
            if k >= 10:
                corners = robot_marker_corners(*truth[1], 0.06)
                px = perception.calibration.to_pixels(corners)
                cv2.fillPoly(image, [np.round(px).astype(np.int32)], twin_settings(CONFIG).look.table)
            observation = perception.process(Frame(image, frame.t_s, frame.index), obstacles=False)
        assert 13 % every, "frame 13 is no periodic search"
        assert (2 in observation.robots) == (case == "whole"), case


def test_headings_stay_continuous_across_plus_minus_pi():
    frames = drive(3.0, [WheelCommand(1, -60.0, 60.0)])  # robot 1 spins left in place
    perception = Perception(CONFIG, track=True)
    unwrapped = [perception.process(f, obstacles=False).robots[1].heading_unwrapped_rad for f, _ in frames]
    steps = np.diff(unwrapped)
    assert np.all(steps > -1e-3) and steps.max() < 0.5  # no jump of 2 pi
    assert unwrapped[-1] - unwrapped[0] > 2 * np.pi  # more than a full turn, passing +-pi
