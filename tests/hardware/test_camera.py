"""The OpenCV camera against real byte streams: the twin's MJPEG stream and a video file."""

from __future__ import annotations

import threading
import time

import cv2
import numpy as np
import pytest

from hardware.camera import CameraError, OpenCVCamera
from stack.config import load_config
from stack.perception.pipeline import Perception
from twin.mjpeg import MjpegServer
from twin.renderer import SyntheticCamera

pytestmark = pytest.mark.realtime

CONFIG = load_config("four_robots")
POSES = np.array([[*r.start_xy_m, 0.4] for r in CONFIG.scenario.robots])


@pytest.fixture
def stream():
    renderer = SyntheticCamera(CONFIG, [r.id for r in CONFIG.scenario.robots])
    server = MjpegServer()
    stop = threading.Event()

    server.publish_pause = False

    def feed():
        while not stop.is_set():
            if not server.publish_pause:
                server.publish(renderer.render(POSES))
            time.sleep(1 / 30)

    thread = threading.Thread(target=feed, daemon=True)
    thread.start()
    yield server
    stop.set()
    thread.join()
    server.close()


def test_frames_from_the_mjpeg_stream_are_perceived_like_rendered_ones(stream):
    camera = OpenCVCamera(stream.url, CONFIG.camera)
    try:
        frames = [camera.read() for _ in range(5)]
    finally:
        camera.close()
    assert all(f is not None for f in frames)
    assert frames[0].image.shape == (720, 1280, 3)
    assert [f.index for f in frames] == sorted({f.index for f in frames})
    observation = Perception(CONFIG).process(frames[-1])
    assert set(observation.robots) == {1, 2, 3, 4}
    for k, robot in enumerate(CONFIG.scenario.robots):
        seen = observation.robots[robot.id]
        assert np.hypot(seen.x_m - POSES[k, 0], seen.y_m - POSES[k, 1]) < 1e-3  # through JPEG at quality 90


def video_file(path, frames: int):
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 30, (1280, 720))
    renderer = SyntheticCamera(CONFIG, [r.id for r in CONFIG.scenario.robots])
    for _ in range(frames):
        writer.write(cv2.cvtColor(renderer.render(POSES), cv2.COLOR_GRAY2BGR))
    writer.release()
    return path


def test_a_video_file_is_a_source_too(tmp_path):
    path = video_file(tmp_path / "table.avi", 10)
    camera = OpenCVCamera(str(path), CONFIG.camera, reconnect_every_s=1e9, frame_timeout_s=0.2)
    frames = [camera.read() for _ in range(12)]
    camera.close()
    got = [f for f in frames if f is not None]
    assert got and [f.index for f in got] == sorted(f.index for f in got)
    assert camera.stats.frames == 10  # every frame of the file was decoded
    assert camera.stats.read_failures == 1  # the end of the file, then no retry yet
    assert camera.stats.stalls >= 2  # and the reads after it waited in vain


def test_a_frame_is_dated_the_configured_latency_before_its_arrival(tmp_path):
    path = video_file(tmp_path / "table.avi", 3)
    camera = OpenCVCamera(
        str(path), CONFIG.camera, reconnect_every_s=1e9, latency_s=0.09, clock=lambda: 100.0
    )
    try:
        frame = camera.read()
    finally:
        camera.close()
    assert frame is not None and frame.t_s == pytest.approx(100.0 - 0.09)


def test_a_stalled_stream_gives_none_instead_of_blocking(stream):
    camera = OpenCVCamera(stream.url, CONFIG.camera, frame_timeout_s=0.2)
    try:
        assert camera.read() is not None
        stream.publish_pause = True
        stalled: list = []
        reader = threading.Thread(target=lambda: stalled.extend(camera.read() for _ in range(3)))
        reader.start()
        reader.join(timeout=30.0)  # a generous bound: the reads must return, not hang
        assert not reader.is_alive()
        assert any(f is None for f in stalled) and camera.stats.stalls >= 1
    finally:
        camera.close()


def test_a_missing_camera_is_a_clear_error():
    with pytest.raises(CameraError, match="camera '/dev/video99': cannot open it"):
        OpenCVCamera("/dev/video99", CONFIG.camera)
    with pytest.raises(CameraError, match="cannot open it"):
        OpenCVCamera("http://127.0.0.1:9/stream.mjpg", CONFIG.camera)
