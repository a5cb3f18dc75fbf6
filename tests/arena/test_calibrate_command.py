"""``arena calibrate board``: a board OpenCV reads back whole, printed at its true size."""

from __future__ import annotations

import re
import tomllib
import zlib

import cv2
import numpy as np
import pytest
from PIL import Image

from arena.cli import main
from stack.perception.charuco import BoardSpec

MM_PER_PT = 25.4 / 72


def test_the_png_is_a_board_opencv_detects_whole_at_the_stated_resolution(tmp_path, capsys):
    out = tmp_path / "board.png"
    assert main(["calibrate", "board", "--out", str(out), "--squares", "6x4", "--dpi", "200"]) == 0
    assert "6 x 4 squares of 30.0 mm, 180 x 120 mm, DICT_5X5_100" in capsys.readouterr().out
    params = tomllib.loads((tmp_path / "board.toml").read_text())["board"]
    spec = BoardSpec(**params)
    assert (spec.squares_x, spec.squares_y, spec.square_m, spec.marker_m) == (6, 4, 0.03, 0.022)
    with Image.open(out) as png:
        # a whole number of pixels per square (236 at 200 dpi), the resolution they print true at
        dpi = png.info["dpi"]
        assert dpi == pytest.approx((200, 200), abs=0.5)
        assert png.size == (6 * 236, 4 * 236)
        assert (png.size[0] / dpi[0] * 25.4, png.size[1] / dpi[1] * 25.4) == pytest.approx(
            (180, 120), abs=0.02
        )
        image = np.asarray(png.convert("L"))
    framed = cv2.copyMakeBorder(image, 40, 40, 40, 40, cv2.BORDER_CONSTANT, value=255)  # the paper round it
    corners, ids, _, _ = cv2.aruco.CharucoDetector(spec.board()).detectBoard(framed)
    assert ids is not None and len(ids) == spec.inner_corners == 15
    # one square is 30 mm at 200 dpi: neighbouring corners 236.2 px apart
    step = np.linalg.norm(np.diff(corners[:2, 0], axis=0))
    assert step == pytest.approx(30 / 25.4 * 200, rel=0.01)


@pytest.mark.parametrize(("paper", "page_mm"), [("a4", (297.0, 210.0)), ("letter", (279.4, 215.9))])
def test_the_pdf_puts_the_board_at_its_true_size_on_the_page(tmp_path, paper, page_mm):
    out = tmp_path / "board.pdf"
    assert main(["calibrate", "board", "--out", str(out), "--paper", paper]) == 0
    data = out.read_bytes()
    box = [float(v) for v in re.search(rb"/MediaBox \[([^\]]*)\]", data).group(1).split()]
    assert (box[2] * MM_PER_PT, box[3] * MM_PER_PT) == pytest.approx(page_mm, abs=0.01)  # landscape
    placed = []
    for stream in re.finditer(rb"stream\r?\n(.*?)\r?\nendstream", data, re.S):
        try:
            text = zlib.decompress(stream.group(1))
        except zlib.error:
            continue
        placed += re.findall(rb"([\d.]+) 0 0\s+-([\d.]+) 0 [\d.]+ cm /I\d+ Do", text)
    ((width, height),) = placed
    assert float(width) * MM_PER_PT == pytest.approx(210.0, abs=0.005)
    assert float(height) * MM_PER_PT == pytest.approx(150.0, abs=0.005)


@pytest.mark.parametrize(
    ("argv", "error"),
    [
        (["--squares", "12x9"], "a 360 x 270 mm board does not fit a4 (273 x 172 mm inside the margins)"),
        (["--dictionary", "DICT_NOPE"], "unknown dictionary 'DICT_NOPE': OpenCV has DICT_4X4_100"),
        (["--marker", "0.03"], "the marker (0.03 m) must be smaller than the square (0.03 m)"),
        (["--squares", "2x5"], "a board needs at least 3 x 3 squares, got 2 x 5"),
        (
            ["--squares", "11x10", "--square", "0.015", "--marker", "0.011", "--dictionary", "DICT_4X4_50"],
            "DICT_4X4_50 has 50 markers; a 11 x 10 board needs 55",
        ),
    ],
)
def test_a_board_that_cannot_be_made_is_one_line(tmp_path, capsys, argv, error):
    assert main(["calibrate", "board", "--out", str(tmp_path / "board.pdf"), *argv]) == 2
    assert error in capsys.readouterr().err
    assert not (tmp_path / "board.pdf").exists() and not (tmp_path / "board.toml").exists()


def test_squares_that_are_not_across_x_down_are_a_usage_error(tmp_path, capsys):
    with pytest.raises(SystemExit) as exited:
        main(["calibrate", "board", "--out", str(tmp_path / "board.pdf"), "--squares", "seven"])
    assert exited.value.code == 2
    assert "expected squares across x down such as 7x5, got 'seven'" in capsys.readouterr().err


def test_a_file_of_another_kind_is_refused(tmp_path, capsys):
    assert main(["calibrate", "board", "--out", str(tmp_path / "board.svg")]) == 2
    assert "the board is written as .pdf or .png, not .svg" in capsys.readouterr().err
