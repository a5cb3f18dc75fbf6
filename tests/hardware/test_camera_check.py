"""``arena hardware check --camera``: the table calibrated through the configured lens, and the
table's edges say whether that lens is the camera's."""

from __future__ import annotations

import re
import threading

import numpy as np
import pytest

from arena.cli import main
from stack.config import load_config
from twin.mjpeg import MjpegServer
from twin.renderer import SyntheticCamera


@pytest.fixture
def webcam_stream():
    """A C920-class camera over the table (the webcam profile), streamed as MJPEG."""
    config = load_config("four_robots", profile="webcam")
    image = SyntheticCamera(config, [r.id for r in config.scenario.robots]).render(
        np.array([[*r.start_xy_m, 0.0] for r in config.scenario.robots])
    )
    server = MjpegServer()
    done = threading.Event()

    def publish() -> None:
        while not done.wait(1 / 30):
            server.publish(image)

    thread = threading.Thread(target=publish, daemon=True)
    thread.start()
    yield server.url
    done.set()
    thread.join()
    server.close()


def test_through_the_cameras_own_lens_the_table_fits_its_edges(webcam_stream, capsys):
    assert main(["hardware", "check", "--camera", webcam_stream, "--profile", "webcam"]) == 0
    out = capsys.readouterr().out
    assert "reference markers 4/4 (100, 101, 102, 103)" in out and "4 robots in view" in out
    median, worst = (
        float(v) for v in re.search(r"within ([\d.]+) mm \(median; worst ([\d.]+) mm\)", out).groups()
    )
    assert median < 0.2 and worst < 0.5 and "warning" not in out


def test_a_lens_the_config_does_not_describe_is_named_with_what_to_do(webcam_stream, capsys):
    assert main(["hardware", "check", "--camera", webcam_stream]) == 0
    out = capsys.readouterr().out
    assert "without distortion" in out
    worst = float(re.search(r"worst ([\d.]+) mm\) of where", out).group(1))
    assert worst > 1.0
    assert "the lens bends the table more than the config says; measure it (arena calibrate camera)" in out


def test_nothing_to_check_or_no_camera_is_one_line(capsys):
    assert main(["hardware", "check"]) == 2
    assert main(["hardware", "check", "--camera", "/dev/video-none"]) == 2
    err = capsys.readouterr().err
    assert "give --serial PORT, --camera SOURCE, or both" in err
    assert "camera '/dev/video-none': cannot open it" in err
