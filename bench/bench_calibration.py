"""Lens calibration: how close to the twin's lens, beside OpenCV's plain calibration of the same
views, and what a fresh ``arena calibrate camera`` costs beside ``python -c "import numpy, cv2"``.

    python bench/bench_calibration.py [--views 20] [--seeds 5]

Views of the default board are rendered through the webcam profile's lens (C920-class) at
seeded poses. The plain pipeline is OpenCV's own: ``CharucoDetector.detectBoard`` on every
view, ``matchImagePoints``, ``calibrateCamera`` on all of them. microbot-arena's adds the
rejections (too few corners, corners on one line, views that do not fit the others).
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from common import report  # noqa: E402

from stack.config import load_config  # noqa: E402
from stack.perception.charuco import BoardSpec  # noqa: E402
from stack.perception.lens_calibration import BoardFinder, BoardView, calibrate  # noqa: E402
from twin.board_views import BoardViewRenderer, board_poses  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def plain_opencv(
    images: list[np.ndarray], spec: BoardSpec, size: tuple[int, int]
) -> tuple[np.ndarray, float]:
    board = spec.board()
    detector = cv2.aruco.CharucoDetector(board)
    objects, points = [], []
    for image in images:
        corners, ids, _, _ = detector.detectBoard(image)
        if ids is None or len(ids) < 4:
            continue
        o, i = board.matchImagePoints(corners, ids)
        objects.append(o)
        points.append(i)
    rms, K, _, _, _ = cv2.calibrateCamera(objects, points, size, None, None)
    return K, rms


def ours(images: list[np.ndarray], spec: BoardSpec, size: tuple[int, int]) -> tuple[np.ndarray, float]:
    finder = BoardFinder(spec)
    views = [v for k, im in enumerate(images) if isinstance(v := finder.find(im, f"view {k}"), BoardView)]
    result = calibrate(views, size)
    return result.K, result.rms_px


def wall(argv: list[str]) -> float:
    started = time.perf_counter()
    subprocess.run(argv, check=True, capture_output=True, cwd=ROOT)
    return time.perf_counter() - started


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--views", type=int, default=20)
    parser.add_argument("--seeds", type=int, default=5)
    args = parser.parse_args()
    camera = load_config("four_robots", profile="webcam").camera
    spec = BoardSpec()
    size = (camera.width_px, camera.height_px)
    (fx, fy), (cx, cy) = camera.focal_px(), camera.principal_point_px()
    renderer = BoardViewRenderer(camera, spec)
    errors: dict[str, list[tuple[float, float, float]]] = {"microbot-arena": [], "plain OpenCV": []}
    timings: dict[str, list[float]] = {"microbot-arena": [], "plain OpenCV": []}
    first_views: list[np.ndarray] = []
    for seed in range(args.seeds):
        images = [
            renderer.render(p) for p in board_poses(camera, spec, args.views, np.random.default_rng(seed))
        ]
        first_views = first_views or images
        for name, run in (("microbot-arena", ours), ("plain OpenCV", plain_opencv)):
            started = time.perf_counter()
            K, rms = run(images, spec, size)
            timings[name].append(time.perf_counter() - started)
            focal = max(abs(K[0, 0] / fx - 1), abs(K[1, 1] / fy - 1)) * 100
            errors[name].append((focal, float(np.hypot(K[0, 2] - cx, K[1, 2] - cy)), rms))
    rows = []
    for name, runs in errors.items():
        focal, centre, rms = (np.array(column) for column in zip(*runs, strict=True))
        rows.append(
            (
                f"{name} ({args.seeds} seeds x {args.views} views)",
                f"focal error worst {focal.max():.3f} % (median {np.median(focal):.3f} %), "
                f"principal point worst {centre.max():.2f} px (median {np.median(centre):.2f} px), "
                f"RMS worst {rms.max():.3f} px, "
                f"{statistics.median(timings[name]):.2f} s",
            )
        )
    report("lens calibration against the twin's C920-class lens (aim: 0.3 %, 2 px, RMS 0.3 px)", rows)

    with tempfile.TemporaryDirectory() as folder:
        paths = []
        for k, image in enumerate(first_views):
            paths.append(str(Path(folder) / f"view_{k:02d}.png"))
            cv2.imwrite(paths[-1], image)
        baseline = statistics.median(wall([sys.executable, "-c", "import numpy, cv2"]) for _ in range(5))
        command = statistics.median(
            wall([str(Path(sys.executable).with_name("arena")), "calibrate", "camera", *paths, "--json"])
            for _ in range(3)
        )
    report(
        "a fresh process (median wall time)",
        [
            ('python -c "import numpy, cv2"', f"{baseline:.2f} s"),
            (
                f"arena calibrate camera, {len(first_views)} views",
                f"{command:.2f} s = {command / baseline:.1f}x the baseline",
            ),
        ],
    )


if __name__ == "__main__":
    main()
