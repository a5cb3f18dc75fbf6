"""Perception speed: frame -> poses and obstacles, from scratch and tracking; map rebuild.

    python bench/bench_perception.py          # everything
    python bench/bench_perception.py --lens   # the lens section alone
    python bench/bench_perception.py --swarm  # the swarms alone (16, 50 and 100 robots)

Frames come from the twin (four_robots, with noise, blur, lighting falloff and
a slight tilt); the plain OpenCV pipeline (ArucoDetector with default
parameters on the whole frame, Otsu threshold, contours) is timed on the
same frames for comparison. The lens section does the same through a
C920-class lens (``--profile webcam``: distortion, noise, blur, falloff,
motion blur, MJPEG), perception told the lens, beside the perfect camera.
"""

from __future__ import annotations

import math
import statistics
import sys
import time
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from common import median_seconds, report  # noqa: E402

from stack.config import config_from_dict, load_config  # noqa: E402
from stack.geometry import obstacle_outline  # noqa: E402
from stack.markers import reference_marker_corners  # noqa: E402
from stack.messages import Frame  # noqa: E402
from stack.occupancy import map_from_config  # noqa: E402
from stack.perception.pipeline import Perception  # noqa: E402
from twin.backend import TwinBackend  # noqa: E402
from twin.dataset import SCENARIOS, quality_set, render_frames, score  # noqa: E402
from twin.drive import WanderPattern  # noqa: E402

OPENCV_THREADS = cv2.getNumThreads()
"""OpenCV's own thread count, before perception sets the project's."""


def hard_config():
    base = load_config("four_robots").model_dump(mode="json")
    base["backend"]["twin"]["effects"].update(
        noise_std=4.0, blur_sigma_px=1.0, lighting_falloff=0.25, motion_blur=True
    )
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


def plain_opencv_perceive(item):
    """The plain pipeline, scored: OpenCV's detector with sub-pixel corners, a
    homography from the reference markers, Otsu's threshold, outer contours."""
    config = item.config
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    detector = cv2.aruco.ArucoDetector(
        cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_ARUCO_ORIGINAL), params
    )
    corners, ids, _ = detector.detectMarkers(item.image)
    found = (
        {} if ids is None else {int(i): c.reshape(4, 2) for c, i in zip(corners, ids.ravel(), strict=True)}
    )
    reference = reference_marker_corners(config)
    seen = [i for i in reference if i in found]
    if len(seen) < 2:
        return {}, [], False
    H, _ = cv2.findHomography(
        np.concatenate([found[i] for i in seen]), np.concatenate([reference[i] for i in seen])
    )

    def to_table(px):
        return cv2.perspectiveTransform(px.reshape(-1, 1, 2).astype(np.float64), H).reshape(-1, 2)

    robots = {}
    for marker_id, c in found.items():
        if marker_id in reference:
            continue
        m = to_table(c)
        front = (m[0] + m[1]) / 2 - m.mean(axis=0)
        robots[marker_id] = (*m.mean(axis=0), float(np.arctan2(front[1], front[0])))
    _, dark = cv2.threshold(item.image, 0, 255, cv2.THRESH_BINARY_INV | cv2.THRESH_OTSU)
    table = np.zeros_like(dark)
    inset = np.array([[0.004, 0.004], [1.196, 0.004], [1.196, 0.796], [0.004, 0.796]])
    cv2.fillPoly(
        table,
        [np.round(cv2.perspectiveTransform(inset.reshape(-1, 1, 2), np.linalg.inv(H))).astype(np.int32)],
        255,
    )
    for c in found.values():  # markers and, around robot markers, the robot body
        centre = c.mean(axis=0)
        cv2.fillPoly(table, [np.round(centre + (c - centre) * 2.0).astype(np.int32)], 0)
    contours, _ = cv2.findContours(dark & table, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    obstacles = [
        to_table(cv2.approxPolyDP(c, 1.0, True).reshape(-1, 2)) for c in contours if cv2.contourArea(c) > 12
    ]
    return robots, obstacles, True


def project_perceive(item):
    observation = Perception(item.config).process(Frame(item.image, 0.0, 0))
    robots = {i: (p.x_m, p.y_m, p.heading_rad) for i, p in observation.robots.items()}
    return robots, observation.obstacles, observation.calibrated


def quality() -> None:
    frames = quality_set()
    rows = []
    for name, perceive in (
        ("microbot-arena", project_perceive),
        ("plain OpenCV pipeline", plain_opencv_perceive),
    ):
        for subset, items in (
            ("clean", [f for f in frames if "clean" in f.label]),
            ("hard", [f for f in frames if "hard" in f.label]),
        ):
            s = score(items, perceive).summary()
            rows.append(
                (
                    f"{name}, {subset} ({len(items)} frames)",
                    f"position p95 {s['position_p95_mm']:.3f} mm, "
                    f"heading p95 {s['heading_p95_deg']:.3f} deg, "
                    f"IoU median {s['iou_median']:.4f} worst {s['iou_worst']:.4f}, "
                    f"missing {int(s['missing'])}, spurious {int(s['spurious'])}",
                )
            )
    report("perception quality on the seeded quality set (twin ground truth)", rows)


def map_rebuild() -> None:
    rows = []
    for name in ("four_robots", "maze", "geometric", "concave_rooms"):
        config = load_config(name)
        outlines = [obstacle_outline(o) for o in config.scenario.obstacles]
        robots = [(*r.start_xy_m, 0.0424) for r in config.scenario.robots]
        seconds = median_seconds(
            lambda c=config, o=outlines, d=robots: map_from_config(c, o, discs_m=d), repeats=15
        )
        rows.append(
            (f"{name}: occupancy grid 600x400 + distance field + guard band", f"{seconds * 1e3:.2f} ms")
        )
    report("map rebuild (median of 15)", rows)


def webcam(name: str, lensed: bool):
    """The scenario seen by the webcam profile, through its lens or (``lensed=False``) through a
    perfect one at the same scale: the same noise, blur, falloff, motion blur and MJPEG."""
    tree = load_config(name, profile="webcam").model_dump(mode="json")
    if not lensed:
        scale = tree["camera"]["fx"] / tree["camera"]["height_m"]
        tree["camera"].update(dict.fromkeys(("fx", "fy", "cx", "cy")), px_per_m=scale)
        tree["camera"].update(dict.fromkeys(("k1", "k2", "p1", "p2", "k3"), 0.0))
    return config_from_dict(tree, source=f"<{name}, webcam{'' if lensed else ' without its lens'}>")


def lens() -> None:
    """Quality and time per frame through a C920-class lens, beside the perfect camera."""
    rows = []
    rng = np.random.default_rng(11)
    for label, lensed in (("perfect lens", False), ("C920-class lens", True)):
        items = []
        for name in SCENARIOS:
            items += render_frames(webcam(name, lensed), 4, rng, name)
        for who, perceive in (("microbot-arena", project_perceive), ("plain OpenCV", plain_opencv_perceive)):
            s = score(items, perceive).summary()
            rows.append(
                (
                    f"{label}, {who} ({len(items)} frames)",
                    f"position p95 {s['position_p95_mm']:.3f} mm, "
                    f"heading p95 {s['heading_p95_deg']:.3f} deg, "
                    f"IoU median {s['iou_median']:.4f} worst {s['iou_worst']:.4f}, "
                    f"missing {int(s['missing'])}",
                )
            )
    report(
        "perception quality, webcam profile with and without its lens (twin ground truth; "
        "microbot-arena told the lens)",
        rows,
    )
    timing = {}
    for label, config in (
        ("perfect lens", webcam("four_robots", False)),
        ("C920 lens", webcam("four_robots", True)),
    ):
        sample = frames(config, 120)
        scratch, tracking = Perception(config, track=False), Perception(config, track=True)
        ours = cv2.getNumThreads()
        cv2.setNumThreads(OPENCV_THREADS)
        plain = per_frame_ms(plain_opencv(config), sample)
        cv2.setNumThreads(ours)
        times = []
        for frame in sample:
            started = time.perf_counter()
            tracking.process(frame)
            times.append(time.perf_counter() - started)
        timing[label] = (
            plain,
            per_frame_ms(lambda f, p=scratch: p.process(f), sample),
            statistics.fmean(times) * 1e3,
        )
    base = timing["perfect lens"]
    report(
        "perception time, webcam profile with and without its lens (median ms per frame; mean for tracking)",
        [
            (
                f"{label}: {what}",
                f"{ms:.2f} ms = {ms / base[k]:.2f}x the perfect lens's, "
                f"{ms / figures[0]:.2f}x the plain pipeline",
            )
            for label, figures in timing.items()
            for k, (what, ms) in enumerate(
                zip(("plain OpenCV pipeline", "from scratch", "tracking mean"), figures, strict=True)
            )
        ],
    )


def swarm() -> None:
    """The antipodal swarms' frames (1280 x 720, 2560 x 1600, 2880 x 2880 px; 16, 50 and 100
    robot markers): our perception from scratch and tracking beside OpenCV's plain detector
    on the same frames, and how many robots each finds, and how far from the truth."""
    rows = []
    for n in (16, 50, 100):
        config = load_config(f"antipodal_{n}")
        backend = TwinBackend(config, seed=1)
        ids = [int(i) for i in backend.world.ids]
        pattern = WanderPattern.seeded(ids, config.robot.max_wheel_rpm, np.random.default_rng(1))
        sample = []
        while len(sample) < 20:  # the robots wandering, so tracking sees them move
            frame = backend.camera.read()
            backend.radio.send_wheels(pattern.commands(backend.clock.now()))
            if frame is not None:
                sample.append(frame)
                truth = backend.world.poses()
        detector = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_ARUCO_ORIGINAL))
        plain_ms = per_frame_ms(lambda f, d=detector: d.detectMarkers(f.image), sample, repeats=1)
        corners, ids, _ = detector.detectMarkers(sample[-1].image)
        plain_found = 0 if ids is None else len(set(ids.ravel()) - set(config.markers.reference_ids))
        scratch = Perception(config, track=False)
        scratch_ms = per_frame_ms(lambda f, p=scratch: p.process(f, obstacles=False), sample, repeats=1)
        tracking = Perception(config, track=True)
        times = []
        for frame in sample:
            started = time.perf_counter()
            seen = tracking.process(frame, obstacles=False)
            times.append(time.perf_counter() - started)
        track_ms = statistics.median(times) * 1e3
        occluded_ms = occluded_tracking_ms(config, backend, pattern, tracking)
        errors = [
            math.hypot(seen.robots[rid].x_m - truth[k, 0], seen.robots[rid].y_m - truth[k, 1])
            for k, rid in enumerate(backend.world.ids)
            if rid in seen.robots
        ]
        rows.append(
            (
                f"{n} robots, {config.camera.width_px} x {config.camera.height_px} px",
                f"plain detector {plain_ms:.1f} ms ({plain_found} robots); ours from scratch "
                f"{scratch_ms:.1f} ms = {scratch_ms / plain_ms:.2f}x, tracking {track_ms:.1f} ms"
                f" = {track_ms / plain_ms:.2f}x ({len(seen.robots)} robots, worst "
                f"{max(errors) * 1000:.2f} mm off); tracking with {OCCLUDED} markers hidden "
                f"{occluded_ms:.1f} ms = {occluded_ms / plain_ms:.2f}x",
            )
        )
    report("perception of the swarms (median ms per frame; poses only, robots wandering)", rows)


OCCLUDED = 3
"""Markers hidden at once in the swarm's occlusion row (the soaks' faults hide a few at a time)."""


def occluded_tracking_ms(config, backend, pattern, tracking: Perception) -> float:
    """Median tracking time per frame while ``OCCLUDED`` robots are hidden but not yet
    lost (the frames before ``lost_after_s``): what an occlusion costs the loop."""
    renderer = backend.camera.renderer
    renderer.hidden = set(int(i) for i in backend.world.ids[:OCCLUDED])
    hidden_since = backend.clock.now()
    times = []
    while backend.clock.now() - hidden_since < config.perception.lost_after_s:
        frame = backend.camera.read()
        backend.radio.send_wheels(pattern.commands(backend.clock.now()))
        if frame is None:
            continue
        started = time.perf_counter()
        tracking.process(frame, obstacles=False)
        times.append(time.perf_counter() - started)
    renderer.hidden = set()
    return statistics.median(times) * 1e3


def main() -> None:
    if "--lens" in sys.argv:
        lens()
        return
    if "--swarm" in sys.argv:
        swarm()
        return
    quality()
    lens()
    swarm()
    map_rebuild()
    config = hard_config()
    sample = frames(config, 120)
    scratch = Perception(config, track=False)
    poses_only = Perception(config, track=False)
    tracking = Perception(config, track=True)
    tracking_poses = Perception(config, track=True)
    ours = cv2.getNumThreads()  # as perception set it (perception.opencv_threads)
    cv2.setNumThreads(OPENCV_THREADS)  # the plain pipeline as OpenCV runs it by default
    plain_ms = per_frame_ms(plain_opencv(config), sample)
    cv2.setNumThreads(ours)
    rows = [
        (f"plain OpenCV pipeline (detect whole frame, Otsu, contours; {OPENCV_THREADS} threads)", plain_ms),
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
        "perception, 1280x720 twin frames with noise, blur, falloff, tilt (median ms per frame; "
        f"the project's own with {ours} OpenCV thread)",
        [(name, f"{ms:.2f} ms = {ms / plain_ms:.2f}x the plain pipeline") for name, ms in rows],
    )


if __name__ == "__main__":
    main()
