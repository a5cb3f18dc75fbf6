"""Bounded runs of ``arena twin render``, ``arena twin drive`` and ``arena twin replay``, and their
failures."""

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


WIDER_WHEELS = """
[robot.units.1]
wheel_radius_m = [0.0168, 0.0164]
[robot.units.2]
wheel_radius_m = [0.0156, 0.0161]
"""
"""Robots built with wheels 2.5 to 5 % off the nominal 16 mm, which the stack does not know of."""


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Two twin runs of hardware_smoke: on the nominal twin, and on robots with wider wheels."""
    root = tmp_path_factory.mktemp("replay")
    wheels = root / "wider_wheels.toml"
    wheels.write_text(WIDER_WHEELS)
    made = {}
    for name, profile in (("nominal", []), ("wider", ["--profile", str(wheels)])):
        out = root / name
        argv = ["run", "hardware_smoke", "--out", str(out), "--rerun", "off", "--no-progress", *profile]
        assert main(argv) == 0
        made[name] = out
    made["profile"] = wheels
    return made


def replayed(capsys, *argv: str) -> dict:
    capsys.readouterr()
    assert main(["twin", "replay", *argv, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_a_twin_run_replayed_on_its_own_twin_follows_it_to_a_tenth_of_a_millimetre(runs, capsys):
    """The same twin and seed: the same physics and radio draws; what is left is perception's
    error on the run's frames (measured: 0.007 mm; a run fed the truth replays to 0.0005 mm)."""
    figures = replayed(capsys, str(runs["nominal"]))
    summary = json.loads((runs["nominal"] / "summary.json").read_text())
    assert figures["scenario"] == "hardware_smoke" and figures["seed"] == 0 and figures["profile"] is None
    assert figures["run_wall_s"] == summary["wall_s"]
    replay = figures["open_loop"]
    assert set(replay["robots"]) == {"1", "2"}
    assert replay["open_loop_position_rmse_mm"] < 0.05 and replay["open_loop_heading_rmse_deg"] < 0.2
    for rid, robot in replay["robots"].items():
        assert robot["samples"] > 50 and robot["open_loop_position_rmse_mm"] < 0.05, rid
        # the drive ends at the last command that is not zero, plus the settling time
        assert robot["drive_s"][1] <= summary["duration_s"] + 0.5
    assert replay["sim_s"] == pytest.approx(summary["duration_s"], abs=0.01)


def test_a_run_on_wider_wheels_strays_from_the_nominal_twin_and_not_from_the_true_one(runs, capsys):
    nominal = replayed(capsys, str(runs["wider"]))["open_loop"]
    true = replayed(capsys, str(runs["wider"]), "--profile", str(runs["profile"]))["open_loop"]
    # 2.5 to 5 % on 0.25 m routes, open loop: millimetres, and the turns the wheels' difference makes
    assert nominal["open_loop_position_rmse_mm"] > 3.0  # measured: 8.3 mm, and 0.007 mm on the true twin
    assert true["open_loop_position_rmse_mm"] < 0.1
    assert true["open_loop_position_rmse_mm"] < nominal["open_loop_position_rmse_mm"] / 10
    for rid in ("1", "2"):
        assert nominal["robots"][rid]["final_position_error_mm"] > 1.0, rid


def test_replay_prints_each_robot_and_the_fleet(runs, capsys):
    assert main(["twin", "replay", str(runs["nominal"])]) == 0
    text = capsys.readouterr().out
    assert text.startswith(f"replayed {runs['nominal']} open loop on the twin of hardware_smoke in ")
    assert "  robot 1: over its drive (" in text and "  robot 2: over its drive (" in text
    assert "  every robot: position RMSE 0.0" in text


def test_what_is_not_a_run_is_one_line_and_exit_status_2(runs, tmp_path, capsys):
    def refused(*argv: str) -> str:
        capsys.readouterr()
        assert main(["twin", "replay", *argv]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1, err
        return err

    assert "not a folder: give a run's folder" in refused(str(tmp_path / "none"))
    assert f"{tmp_path}: no summary.json: not a run's folder" in refused(str(tmp_path))
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "summary.json").write_text("{not json")
    assert "summary.json: cannot read the run's summary" in refused(str(broken))
    (broken / "summary.json").write_text(json.dumps({"scenario": "hardware_smoke"}))
    assert "not a run's summary: no scenario name or seed" in refused(str(broken))
    (broken / "summary.json").write_text(json.dumps({"scenario": "hardware_smoke", "seed": 0}))
    assert "a folder with no robot_<id>.csv: not a run's folder" in refused(str(broken))
    (broken / "robot_1.csv").write_text("t_s,x_m,y_m\n0.1,0.2,0.3\n")
    err = refused(str(broken))
    assert "robot_1.csv: not a robot log: no column heading_unwrapped_rad, left_rpm, right_rpm" in err
    (broken / "summary.json").write_text(json.dumps({"scenario": "lab_table_7", "seed": 0}))
    assert "the run's scenario: unknown scenario 'lab_table_7'" in refused(str(broken))
    assert "give its file (--config FILE)" in refused(str(broken))


def test_a_run_of_robots_the_scenario_lacks_is_refused_by_name(runs, tmp_path, capsys):
    import shutil

    run = tmp_path / "run"
    shutil.copytree(runs["nominal"], run)
    shutil.copy(run / "robot_2.csv", run / "robot_7.csv")
    capsys.readouterr()
    assert main(["twin", "replay", str(run)]) == 2
    err = capsys.readouterr().err
    assert "robots [7] are in the run but not in scenario 'hardware_smoke' (its robots: [1, 2])" in err


def test_closed_loop_the_twin_of_a_twin_run_drives_as_the_run_did(runs, capsys):
    """The same scenario, controller, safety filter, feedback and seed on the same twin: the
    same routes and the same figures, to the summary's digits."""
    closed = replayed(capsys, str(runs["nominal"]), "--closed-loop")["closed_loop"]
    assert closed["ended_by"] == "finished" and set(closed["robots"]) == {"1", "2"}
    for rid, robot in closed["robots"].items():
        assert set(robot) >= {"time_to_goal_s", "driven_length_m", "total_variation_rpm"}
        for name, pair in robot.items():
            assert pair["twin"] == pytest.approx(pair["run"], rel=1e-3, abs=1e-4), (rid, name)


def test_closed_loop_wider_wheels_change_the_time_to_goal_but_not_on_the_twin_built_so(runs, capsys):
    nominal = replayed(capsys, str(runs["wider"]), "--closed-loop")["closed_loop"]["robots"]
    true = replayed(capsys, str(runs["wider"]), "--closed-loop", "--profile", str(runs["profile"]))
    goal = nominal["1"]["time_to_goal_s"]  # measured: 6.53 s on 5 % wider wheels, 6.77 s nominal
    assert abs(goal["twin"] - goal["run"]) > 0.1
    for rid, robot in true["closed_loop"]["robots"].items():
        assert robot["time_to_goal_s"]["twin"] == pytest.approx(robot["time_to_goal_s"]["run"], abs=1e-3), rid


def test_closed_loop_figures_are_printed_beside_the_runs(runs, capsys):
    assert main(["twin", "replay", str(runs["nominal"]), "--closed-loop"]) == 0
    text = capsys.readouterr().out
    assert "closed loop on the twin in " in text and ": finished" in text
    assert "  robot 1: time_to_goal_s " in text and "(twin " in text


def test_closed_loop_of_a_run_whose_controller_the_twin_lacks_is_one_line(runs, tmp_path, capsys):
    import shutil

    run = tmp_path / "run"
    shutil.copytree(runs["nominal"], run)
    summary = json.loads((run / "summary.json").read_text())
    (run / "summary.json").write_text(json.dumps({**summary, "controller": "lab program"}))
    capsys.readouterr()
    assert main(["twin", "replay", str(run), "--closed-loop"]) == 2
    err = capsys.readouterr().err
    assert "the run's controller or safety filter is not the twin's: unknown controller 'lab program'" in err
