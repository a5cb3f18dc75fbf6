"""``arena calibrate camera``: photographs or a live camera of the board -> a camera profile that
``--profile`` lays over a scenario, so detection through a C920-class lens is as good as through
a perfect one; a bad set of views is one line."""

from __future__ import annotations

import json
import threading
import tomllib

import cv2
import numpy as np
import pytest

from arena.cli import main
from stack.config import load_config
from stack.perception.charuco import BoardSpec
from twin.board_views import BoardViewRenderer, board_poses
from twin.dataset import render_frames, score
from twin.mjpeg import MjpegServer

WEBCAM = load_config("four_robots", profile="webcam")
SPEC = BoardSpec()


@pytest.fixture(scope="module")
def board_renderer() -> BoardViewRenderer:
    return BoardViewRenderer(WEBCAM.camera, SPEC)


@pytest.fixture(scope="module")
def photographs(tmp_path_factory, board_renderer):
    folder = tmp_path_factory.mktemp("views")
    paths = []
    for k, pose in enumerate(board_poses(WEBCAM.camera, SPEC, 18, np.random.default_rng(0))):
        paths.append(folder / f"view_{k:02d}.png")
        cv2.imwrite(str(paths[-1]), board_renderer.render(pose))
    return paths


def test_photographs_give_a_profile_that_detect_uses(tmp_path, capsys, photographs):
    profile = tmp_path / "lab_camera.toml"
    argv = ["calibrate", "camera", *map(str, photographs), "--out", str(profile), "--json"]
    assert main(argv) == 0
    result = json.loads(capsys.readouterr().out)
    assert set(result) >= {"fx", "fy", "cx", "cy", "dist", "rms_px", "views_used", "views_rejected"}
    assert result["fx"] == pytest.approx(930.0, rel=0.003) and result["rms_px"] < 0.3
    assert result["views_used"] == 18 and result["views_rejected"] == []
    camera = tomllib.loads(profile.read_text())["camera"]
    assert camera["fx"] == pytest.approx(result["fx"]) and camera["width_px"] == 1280
    assert [camera[k] for k in ("k1", "k2", "p1", "p2", "k3")] == pytest.approx(result["dist"])

    # webcam frames of the table, detected through the measured lens (--profile FILE)
    frames = render_frames(WEBCAM, 2, np.random.default_rng(3), "webcam")
    for k, item in enumerate(frames):
        cv2.imwrite(str(tmp_path / f"table_{k}.png"), item.image)
    images = [str(tmp_path / f"table_{k}.png") for k in range(len(frames))]
    assert main(["detect", *images, "--profile", str(profile), "--json"]) == 0
    seen = [json.loads(line) for line in capsys.readouterr().out.splitlines()]

    def perceived(item):
        found = seen[next(k for k, f in enumerate(frames) if f is item)]
        robots = {r["id"]: (r["x"], r["y"], r["heading"]) for r in found["robots"]}
        return robots, [np.array(o) for o in found["obstacles"]], found["calibrated"]

    figures = score(frames, perceived).summary()
    assert figures["missing"] == 0 and figures["position_p95_mm"] < 0.5 and figures["heading_p95_deg"] < 0.5
    assert figures["iou_median"] > 0.98 and figures["iou_worst"] > 0.95


def test_the_text_report_names_each_view_and_warns_of_uncovered_corners(tmp_path, capsys, photographs):
    masked = []
    for path in photographs:  # an operator who never took the board to the frame's corners
        image = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
        for rows in (slice(0, 240), slice(480, 720)):
            for cols in (slice(0, 320), slice(960, 1280)):
                image[rows, cols] = 70
        masked.append(tmp_path / path.name)
        cv2.imwrite(str(masked[-1]), image)
    assert main(["calibrate", "camera", *map(str, masked)]) == 0
    captured = capsys.readouterr()
    assert "lens at 1280 x 720: fx" in captured.out and "RMS reprojection error" in captured.out
    assert f"{masked[0]}: " in captured.out
    assert (
        "warning: no view reached the frame's top-left, top-right, bottom-left, bottom-right corners"
        in captured.err
    )


@pytest.mark.parametrize(
    ("make", "error"),
    [
        (lambda folder, views: views[:3], "3 usable views of the board: a calibration needs at least 5"),
        (lambda folder, views: [_blank(folder, k) for k in range(6)], "0 usable views of the board"),
        (lambda folder, views: [folder / "missing.png"], "no image could be read: nothing to calibrate"),
    ],
    ids=["too few views", "no board", "no image"],
)
def test_a_bad_set_of_views_is_one_line(tmp_path, capsys, photographs, make, error):
    assert main(["calibrate", "camera", *map(str, make(tmp_path, photographs))]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and error in err[0] and "Traceback" not in err[0]


def test_a_wrong_dictionary_is_named_for_each_view(capsys, photographs):
    assert main(["calibrate", "camera", *map(str, photographs[:6]), "--dictionary", "DICT_4X4_50"]) == 2
    captured = capsys.readouterr()
    assert captured.out.count("rejected: no board of DICT_4X4_50, but") == 6
    assert "markers of DICT_5X5_100: check --dictionary" in captured.out
    assert "0 usable views of the board" in captured.err


def test_images_and_a_live_camera_are_one_or_the_other(capsys, photographs):
    assert main(["calibrate", "camera"]) == 2
    assert main(["calibrate", "camera", str(photographs[0]), "--camera", "0"]) == 2
    assert main(["calibrate", "camera", str(photographs[0]), "--out", "lens.yaml"]) == 2
    err = capsys.readouterr().err
    assert err.count("give the board's photographs (IMAGE...) or a live --camera SOURCE") == 2
    assert "--out lens.yaml: a camera profile is a .toml file" in err


def test_a_live_camera_takes_a_view_each_time_the_board_is_held_still(tmp_path, capsys, board_renderer):
    views = [board_renderer.render(p) for p in board_poses(WEBCAM.camera, SPEC, 9, np.random.default_rng(4))]
    server = MjpegServer(jpeg_quality=95)
    done = threading.Event()

    def operator() -> None:
        """Holds the board at each pose for a while, moves it, and starts again."""
        while not done.is_set():
            for image in views:
                for _ in range(8):
                    server.publish(image)
                    if done.wait(1 / 30):
                        return

    thread = threading.Thread(target=operator, daemon=True)
    thread.start()
    try:
        argv = [
            "calibrate",
            "camera",
            "--camera",
            server.url,
            "--frames",
            "7",
            "--save",
            str(tmp_path / "taken"),
        ]
        assert main([*argv, "--out", str(tmp_path / "live.toml")]) == 0
    finally:
        done.set()
        thread.join()
        server.close()
    out = capsys.readouterr().out
    assert "view 01 of 7: " in out and "view 07 of 7: " in out and "no view yet at:" in out
    assert len(list((tmp_path / "taken").glob("view_*.png"))) == 7
    fx = tomllib.loads((tmp_path / "live.toml").read_text())["camera"]["fx"]
    assert fx == pytest.approx(930.0, rel=0.01)


def _blank(folder, k):
    path = folder / f"blank_{k}.png"
    cv2.imwrite(str(path), np.full((720, 1280), 70, np.uint8))
    return path
