"""Every output path is checked before the work starts, and every image depth OpenCV reads is
handled or refused per file while the rest of the batch goes on."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from arena.cli import main


@pytest.fixture(scope="module")
def frame(tmp_path_factory):
    path = tmp_path_factory.mktemp("frame") / "table.png"
    assert main(["twin", "render", "maze", "--out", str(path)]) == 0
    return cv2.imread(str(path))


def test_every_depth_is_handled_or_refused_and_the_batch_goes_on(frame, tmp_path, capsys):
    files = {
        "sixteen.png": frame.astype(np.uint16) * 257,
        "grey.png": cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY),
        "alpha.png": cv2.cvtColor(frame, cv2.COLOR_BGR2BGRA),
        "float.tiff": frame.astype(np.float32) / 255,
        "signed.tiff": frame.astype(np.int8),
    }
    for name, image in files.items():
        assert cv2.imwrite(str(tmp_path / name), image)
    (tmp_path / "broken.png").write_bytes(b"\x89PNG not really")
    names = [*files, "broken.png", "missing.png"]
    status = main(["detect", *(str(tmp_path / n) for n in names), "--annotate", str(tmp_path / "drawn")])
    printed = capsys.readouterr()
    assert status == 1
    for name in ("sixteen.png", "grey.png", "alpha.png", "float.tiff"):
        assert f"{name}: calibrated (markers), 1 robots, 3 obstacles" in printed.out
        assert (tmp_path / "drawn" / f"{name.split('.')[0]}_annotated.png").is_file()
    assert "signed.tiff: an image of int8 pixels: expected 8 or 16 bits" in printed.err
    assert "broken.png: not an image OpenCV can read" in printed.err
    assert "missing.png: no such file" in printed.err


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["twin", "render", "maze", "--out", "{tmp}"], "--out {tmp}: expected an image file name"),
        (
            ["twin", "render", "maze", "--out", "{tmp}/folder.png"],
            "--out {tmp}/folder.png: a folder, not an image file",
        ),
        (
            ["twin", "render", "maze", "--out", "/proc/no/frame.png"],
            "--out /proc/no/frame.png: its folder /proc/no: cannot make the folder",
        ),
        (["twin", "drive", "maze", "--out", "{tmp}/file.txt"], "--out {tmp}/file.txt: a file, not a folder"),
        (
            ["plan", "--scenario", "maze", "--image", "{tmp}/route.txt"],
            "--image {tmp}/route.txt: expected an image",
        ),
        (
            ["detect", "x.png", "--annotate", "{tmp}/file.txt"],
            "--annotate {tmp}/file.txt: a file, not a folder",
        ),
    ],
)
def test_a_bad_output_path_is_one_line_before_any_work(args, expected, tmp_path, capsys):
    (tmp_path / "folder.png").mkdir()
    (tmp_path / "file.txt").write_text("mine")
    assert main([a.format(tmp=tmp_path) for a in args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and expected.format(tmp=tmp_path) in err
    assert (tmp_path / "file.txt").read_text() == "mine"
