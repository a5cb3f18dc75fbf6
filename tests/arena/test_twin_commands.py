"""Bounded runs of ``arena twin render`` and ``arena twin drive``, and their failures."""

from __future__ import annotations

import json

import cv2
import pytest
import rerun.chunk

from arena.cli import main


def test_render_writes_a_frame_with_every_marker(tmp_path, capsys):
    out = tmp_path / "frame.png"
    assert main(["twin", "render", "maze", "--out", str(out)]) == 0
    image = cv2.imread(str(out), cv2.IMREAD_GRAYSCALE)
    assert image.shape == (720, 1280)
    detector = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_ARUCO_ORIGINAL))
    _, ids, _ = detector.detectMarkers(image)
    assert sorted(ids.ravel().tolist()) == [1, 100, 101, 102, 103]
    assert "wrote" in capsys.readouterr().out


def test_drive_writes_frames_a_summary_and_a_recording(tmp_path):
    out = tmp_path / "drive"
    code = main(["twin", "drive", "four_robots", "--duration", "2", "--out", str(out), "--no-progress"])
    assert code == 0
    summary = json.loads((out / "drive.json").read_text())
    assert summary["frames"] == 61  # 0 .. 2 s at 30 fps
    assert summary["real_time_factor"] > 1
    assert len(summary["snapshots"]) == 5
    assert all((out / name).is_file() for name in summary["snapshots"])

    rows: dict[str, int] = {}
    for chunk in rerun.chunk.RrdReader(out / "recording.rrd").stream():
        rows[str(chunk.entity_path)] = rows.get(str(chunk.entity_path), 0) + chunk.num_rows
    assert rows["/table/robots/truth"] == 61
    assert rows["/camera/image"] == 21  # every third frame
    assert rows["/table/obstacles"] == 1


def test_drive_is_reproducible_for_a_seed(tmp_path):
    def contacts(seed, name):
        out = tmp_path / name
        main(["twin", "drive", "--duration", "6", "--out", str(out), "--seed", str(seed), "--no-progress"])
        return json.loads((out / "drive.json").read_text())["contacts"]

    assert contacts(3, "a") == contacts(3, "b")


def test_a_bad_scenario_is_one_line_and_exit_status_2(tmp_path, capsys):
    assert main(["twin", "render", "no_such_scenario", "--out", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("arena: error: unknown scenario 'no_such_scenario'")
    assert err.count("\n") == 1
    bad = tmp_path / "bad.toml"
    bad.write_text("[camera]\nwidth_px = -5\n")
    assert main(["twin", "drive", str(bad), "--out", str(tmp_path / "d"), "--no-progress"]) == 2
    assert "camera.width_px: Input should be greater than 0" in capsys.readouterr().err


def test_a_non_positive_duration_is_refused(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["twin", "drive", "--duration", "0", "--out", str(tmp_path), "--no-progress"])
    assert exit_info.value.code == 2
    assert "argument --duration: expected a positive number, got 0" in capsys.readouterr().err
