"""Perception speed: frame -> poses and obstacles, from scratch and tracking; map rebuild.

    python bench/bench_perception.py

Frames come from the twin (four_robots, with noise, blur, lighting falloff and
a slight tilt); the plain OpenCV pipeline (ArucoDetector with default
parameters on the whole frame, Otsu threshold, contours) is timed on the
same frames for comparison.
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from common import report  # noqa: E402

from stack.config import config_from_dict, load_config  # noqa: E402
from stack.perception.pipeline import Perception  # noqa: E402
from stack.runtime.messages import Frame  # noqa: E402
from twin.backend import TwinBackend  # noqa: E402
from twin.drive import WanderPattern  # noqa: E402


def hard_config():
    base = load_config("four_robots").model_dump(mode="json")
    base["effects"].update(noise_std=4.0, blur_sigma_px=1.0, lighting_falloff=0.25, motion_blur=True)
    base["camera"].update(tilt_x_deg=1.0, roll_deg=1.5)
    return config_from_dict(base, source="<bench>")


def frames(config, n: int) -> list[Frame]:
    """A drive's frames: robots wandering, so tracking sees real motion."""
    backend = TwinBackend(config, seed=1)
    ids = [int(i) for i in backend.world.ids]
    pattern = WanderPattern.seeded(ids, config.robot.max_wheel_rpm, np.random.default_rng(1))
    out = []
    while len(out) < n:
        frame = backend.camera.read()
        backend.radio.send_wheels(pattern.commands(backend.clock.now()))
        if frame is not None:
            out.append(frame)
    return out


def per_frame_ms(run, items, repeats: int = 3) -> float:
    """Median over frames of the best of ``repeats`` passes (the machine is shared)."""
    best = [np.inf] * len(items)
    for _ in range(repeats):
        for k, item in enumerate(items):
            started = time.perf_counter()
            run(item)
            best[k] = min(best[k], time.perf_counter() - started)
    return statistics.median(best) * 1e3


def plain_opencv(config):
    detector = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_ARUCO_ORIGINAL))

    def run(frame: Frame) -> None:
        detector.detectMarkers(frame.image)
        _, dark = cv2.threshold(frame.image, 0, 255, cv2.THRESH_BINARY_INV | cv2.THRESH_OTSU)
        cv2.findContours(dark, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)

    return run


def main() -> None:
    config = hard_config()
    sample = frames(config, 120)
    scratch = Perception(config, track=False)
    poses_only = Perception(config, track=False)
    tracking = Perception(config, track=True)
    tracking_poses = Perception(config, track=True)
    rows = [
        (
            "plain OpenCV pipeline (detect whole frame, Otsu, contours)",
            per_frame_ms(plain_opencv(config), sample),
        ),
        ("from scratch: poses + obstacles", per_frame_ms(lambda f: scratch.process(f), sample)),
        ("from scratch: poses only", per_frame_ms(lambda f: poses_only.process(f, obstacles=False), sample)),
    ]
    # Tracking keeps state: time it over the drive in order, one pass.
    for label, perception, with_obstacles in (
        ("tracking: poses + obstacles (obstacles every 15th frame)", tracking, True),
        ("tracking: poses only", tracking_poses, False),
    ):
        times = []
        for frame in sample:
            started = time.perf_counter()
            perception.process(frame, obstacles=with_obstacles)
            times.append(time.perf_counter() - started)
        rows.append((label, statistics.median(times) * 1e3))
        rows.append((label.replace("tracking", "tracking mean"), statistics.fmean(times) * 1e3))
    report(
        "perception, 1280x720 twin frames with noise, blur, falloff, tilt (median ms per frame)",
        [(name, f"{ms:.2f} ms") for name, ms in rows],
    )


if __name__ == "__main__":
    main()
