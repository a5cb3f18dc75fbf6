"""Hardware I/O paths against stand-ins: camera frame latency through the MJPEG stream.

python bench/bench_hardware.py
"""

from __future__ import annotations

import statistics
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from common import report  # noqa: E402

from hardware.camera import OpenCVCamera  # noqa: E402
from hardware.emulator import CoordinatorEmulator  # noqa: E402
from hardware.settings import hardware_settings  # noqa: E402
from hardware.xbee_radio import XBeeRadio  # noqa: E402
from stack.config import load_config  # noqa: E402
from stack.messages import WheelCommand  # noqa: E402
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


def radio_round(spacing_s: float, rounds: int = 30) -> float:
    """Wall time [ms] from queueing four wheel commands to the fourth transmit status,
    through digi-xbee on a pseudo-terminal to the coordinator emulator."""
    config = load_config("four_robots")
    radio_config = config.radio.model_copy(update={"frame_spacing_s": spacing_s})
    with tempfile.TemporaryDirectory() as folder:
        emulator = CoordinatorEmulator(Path(folder) / "xbee", lambda address, payload: None, delay_s=0.0)
        radio = XBeeRadio(str(emulator.link), radio_config, hardware_settings(config).xbee)
        times = []
        try:
            for k in range(rounds):
                started = time.perf_counter()
                radio.send_wheels([WheelCommand(rid, float(k), float(k)) for rid in (1, 2, 3, 4)])
                got = 0
                while got < 4:
                    got += len(radio.poll().statuses)
                    time.sleep(0.0005)
                times.append((time.perf_counter() - started) * 1e3)
        finally:
            radio.close()
            emulator.close()
    return statistics.median(times)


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
    line_ms = (4 * 23 + 4 * 11) * 10 / 115200 * 1e3
    report(
        "radio: four wheel frames, digi-xbee over a pseudo-terminal to the emulator (median of 30 rounds)",
        [
            ("10 ms between frames (the vendor's advice, the default)", f"{radio_round(0.010):.1f} ms"),
            ("no pause between frames (the software path alone)", f"{radio_round(0.0):.1f} ms"),
            ("line time of 4 x 23-byte frames + 4 x 11-byte statuses at 115200 baud", f"{line_ms:.1f} ms"),
        ],
    )


if __name__ == "__main__":
    main()
