"""``arena detect``: JSON lines, the readable table, annotated images, and per-image failures."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from arena.cli import main
from stack.config import load_config
from twin.renderer import SyntheticCamera

CONFIG = load_config("geometric")


@pytest.fixture
def frame_file(tmp_path):
    renderer = SyntheticCamera(CONFIG, [1])
    pose = np.array([[0.10, 0.40, 0.5]])
    path = tmp_path / "table.png"
    cv2.imwrite(str(path), renderer.render(pose))
    return path


def test_json_reports_robots_and_obstacles_in_metres(frame_file, capsys):
    assert main(["detect", str(frame_file), "--config", "geometric", "--json"]) == 0
    [line] = capsys.readouterr().out.strip().splitlines()
    result = json.loads(line)
    assert result["image"] == "table.png" and result["calibrated"] is True
    [robot] = result["robots"]
    assert robot["id"] == 1
    assert robot["x"] == pytest.approx(0.10, abs=5e-4) and robot["y"] == pytest.approx(0.40, abs=5e-4)
    assert robot["heading"] == pytest.approx(0.5, abs=0.01)
    assert len(result["obstacles"]) == len(CONFIG.scenario.obstacles)
    assert result["ms"] > 0


def test_a_bad_image_is_reported_and_the_others_still_run(frame_file, tmp_path, capsys):
    garbage = tmp_path / "garbage.png"
    garbage.write_bytes(b"not a png at all")
    blank = tmp_path / "blank.png"
    cv2.imwrite(str(blank), np.full((720, 1280), 200, np.uint8))
    code = main(
        ["detect", str(tmp_path / "missing.png"), str(garbage), str(blank), str(frame_file), "--json"]
    )
    assert code == 1
    captured = capsys.readouterr()
    assert "missing.png: no such file" in captured.err
    assert "garbage.png: not an image OpenCV can read" in captured.err
    assert "blank.png: fewer than two reference markers (ids 100, 101, 102, 103) found" in captured.err
    lines = [json.loads(line) for line in captured.out.strip().splitlines()]
    assert [entry["image"] for entry in lines] == ["blank.png", "table.png"]
    assert lines[0]["calibrated"] is False and "error" in lines[0]
    assert lines[1]["calibrated"] is True


def test_readable_table_and_annotated_images(frame_file, tmp_path, capsys):
    out = tmp_path / "annotated"
    assert main(["detect", str(frame_file), "--config", "geometric", "--annotate", str(out)]) == 0
    text = capsys.readouterr().out
    assert "table.png: calibrated (markers), 1 robots, 7 obstacles" in text
    assert "robot 1" in text and "heading" in text
    drawn = cv2.imread(str(out / "table_annotated.png"))
    assert drawn.shape == (720, 1280, 3)
