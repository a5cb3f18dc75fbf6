"""A run's camera video keeps its timeline when its encoder falls behind (a dropped frame's
place is held by the frame before it: the video lasts as long as the run), and FFmpeg's line
about WebM's VP8 tag stays out of the run's output."""

from __future__ import annotations

import threading
from types import SimpleNamespace

import numpy as np

import run.video
from run.video import TAG_LINE, CameraVideo

SIZE = (48, 64)


class Bus:
    def __init__(self) -> None:
        self.listeners: list = []

    def subscribe(self, listener, kind) -> None:
        self.listeners.append(listener)


def test_dropped_frames_are_held_so_the_video_lasts_as_long_as_the_run(tmp_path, monkeypatch, capfd):
    import cv2

    first_drawn = threading.Event()
    go_on = threading.Event()

    def drawn(snapshot, image, observation, max_width):  # the first frame stalls the encoder
        if not first_drawn.is_set():
            first_drawn.set()
            assert go_on.wait(60)
        return image

    monkeypatch.setattr(run.video, "drawn_frame", drawn)
    bus = Bus()
    mission = SimpleNamespace(
        config=SimpleNamespace(camera=SimpleNamespace(fps=30.0)), bus=bus, snapshot=lambda: None
    )
    video = CameraVideo(tmp_path / "camera.webm", mission, every=3)
    for tick in range(90):  # 3 s of camera: 30 frames of video at 10 fps
        shade = 20 + 6 * (tick // 3)  # distinct grays, each told apart after VP8 and YUV
        frame = SimpleNamespace(image=np.full((*SIZE, 3), shade, np.uint8))
        bus.listeners[0](SimpleNamespace(frame=frame, observation=object()))
        if tick == 0:
            assert first_drawn.wait(60)
    go_on.set()
    video.close()
    assert video.dropped > 0 and video.held == video.dropped and video.frames == 30
    capture = cv2.VideoCapture(str(tmp_path / "camera.webm"))
    seen = []
    while (read := capture.read())[0]:
        seen.append(float(read[1].mean()))
    assert len(seen) == 30 and capture.get(cv2.CAP_PROP_FPS) == 10.0  # 3 s, as the run
    # frames 1 to 8 were queued behind the stalled first; the rest found the queue full, and
    # the last one queued holds their places
    steps = [round((mean - seen[0]) / 6) for mean in seen]  # each frame's gray, in the steps drawn
    assert steps == [min(k, 8) for k in range(30)], (steps, seen)
    assert TAG_LINE.decode() not in capfd.readouterr().err
