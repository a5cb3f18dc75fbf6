"""Hardware I/O paths against stand-ins: camera frame latency through the MJPEG stream.

python bench/bench_hardware.py
"""

from __future__ import annotations

import statistics
import sys
import threading
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from common import report  # noqa: E402

from hardware.camera import OpenCVCamera  # noqa: E402
from stack.config import load_config  # noqa: E402
from twin.mjpeg import MjpegServer  # noqa: E402
from twin.renderer import SyntheticCamera  # noqa: E402


def mjpeg_latency(frames: int = 150) -> tuple[float, float]:
    """Publish-to-read latency [ms] (median, 95th percentile) of twin frames over HTTP.

    Each frame carries its number in a block of grey levels in its corner, so
    the reader knows which publication it got.
    """
    config = load_config("four_robots")
    renderer = SyntheticCamera(config, [r.id for r in config.scenario.robots])
    poses = np.array([[*r.start_xy_m, 0.4] for r in config.scenario.robots])
    base = renderer.render(poses)
    server = MjpegServer()
    published: dict[int, float] = {}
    stop = threading.Event()

    def feed() -> None:
        k = 0
        while not stop.is_set():
            image = base.copy()
            image[:16, :16] = (k * 37) % 256
            published[(k * 37) % 256] = time.perf_counter()
            server.publish(image)
            k += 1
            time.sleep(1 / 30)

    thread = threading.Thread(target=feed, daemon=True)
    thread.start()
    camera = OpenCVCamera(server.url, config.camera)
    latencies = []
    try:
        for _ in range(frames):
            frame = camera.read()
            arrived = time.perf_counter()
            if frame is None:
                continue
            tag = int(round(float(frame.image[2:14, 2:14].mean())))
            if tag in published:
                latencies.append((arrived - published[tag]) * 1e3)
    finally:
        stop.set()
        thread.join()
        camera.close()
        server.close()
    return statistics.median(latencies), float(np.percentile(latencies, 95))


def main() -> None:
    median, p95 = mjpeg_latency()
    report(
        "camera: twin frames as an MJPEG stream on 127.0.0.1, read by OpenCV's capture",
        [
            (
                "publish-to-read latency (JPEG encode + HTTP + decode)",
                f"median {median:.1f} ms, p95 {p95:.1f} ms",
            )
        ],
    )


if __name__ == "__main__":
    main()
