"""The twin fitted to runs: a run made on a twin built with known wheels, lag and pose latency is
fitted from the nominal twin, and the fit finds them; the profile it writes lays over a
scenario and replays the run closer than the nominal twin."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from run.run_logs import RobotLog
from run.wheel_frames import WHEEL_FRAMES_CSV, RobotFrames, write_wheel_frames
from stack.config import load_config
from tests.conftest import build_config
from twin.fit import FitError, fit_table
from twin.fit_model import FitRun
from twin.fit_profile import profile_toml
from twin.physics import TwinWorld
from twin.replay import replay_open_loop

ROOT = Path(__file__).resolve().parents[2]

FPS = 30.0
RIMS = {1: (1.03 * 0.98, 0.99 * 1.03), 2: (0.98 * 1.04, 1.02 * 0.97)}
"""Each wheel's radius over the nominal times its motor's gain (hidden_table's robots 1 and 2)."""
LAG_S = 0.09
LATENCY_S = 0.09


def table_config(**robot: object):
    """Two robots on an empty table, a radio without jitter."""
    return build_config(
        robots=[
            {"id": 1, "start_xy_m": [0.25, 0.25], "start_heading_deg": 0.0},
            {"id": 2, "start_xy_m": [0.95, 0.55], "start_heading_deg": 180.0},
        ],
        robot=robot,
        radio={"latency_s": 0.004, "latency_jitter_s": 0.0},
        backend={"twin": {"robot": {"traction_force_n": 1000.0}}},
    )


def hidden_config():
    units = {
        str(rid): {"wheel_radius_m": [0.016, 0.016], "motor_gain": list(rims)} for rid, rims in RIMS.items()
    }
    config = table_config(motor_time_constant_s=LAG_S, units=units)
    return config.model_copy(
        update={"timing": config.timing.model_copy(update={"pose_latency_s": LATENCY_S})}
    )


def wheel_commands(seed: int, duration_s: float = 5.0) -> tuple[np.ndarray, np.ndarray]:
    """Tick times at the camera's rate and (T, 2) wheel speeds that hold for half a second each,
    forward and turning (at most 0.5 m from the start: short of the walls and the other
    robot), then a stop for the last second."""
    rng = np.random.default_rng(seed)
    t = np.arange(round((duration_s + 1.0) * FPS)) / FPS
    base = rng.uniform(30.0, 60.0, size=(int(duration_s / 0.5), 1))
    legs = base + rng.uniform(-15.0, 15.0, size=base.shape) * np.array([[1.0, -1.0]])
    rpm = legs[np.minimum((t / 0.5).astype(int), len(legs) - 1)]
    rpm[t >= duration_s] = 0.0
    return t, rpm


def table_run(seed: int) -> list[RobotLog]:
    """The poses a camera LATENCY_S late saw of the hidden twin's robots driven by wheel frames
    sent 5 ms after each tick."""
    config = hidden_config()
    logs = []
    for rid in RIMS:
        t, rpm = wheel_commands(seed + rid)
        start = next(r for r in config.scenario.robots if r.id == rid)
        # poses that change every row: each row's pose appears at its own tick
        x, y = start.start_xy_m
        pose = np.column_stack(
            [
                x + 1e-9 * np.arange(len(t)),
                np.full(len(t), y),
                np.full(len(t), np.radians(start.start_heading_deg)),
            ]
        )
        logs.append(RobotLog(rid, t, pose, rpm, RobotFrames(rid, t + 0.005, rpm)))
    replay = replay_open_loop(config, logs)
    return [
        RobotLog(log.robot_id, log.t_s, replay.robots[log.robot_id].twin_pose, log.wheel_rpm, log.frames)
        for log in logs
    ]


@pytest.fixture(scope="module")
def fitted():
    config = table_config()
    return config, fit_table(config, [FitRun("run-a", table_run(seed=1))], step_s=TwinWorld(config).step_s)


def test_a_run_that_pushes_a_robot_against_the_table_s_edge_still_fits_its_wheels():
    # seed 3 drives robot 1 into the table's edge: the rest of its run is centimetres off,
    # which least squares alone bent the wheels 4.8 % to explain
    config = table_config()
    logs = table_run(seed=3)
    assert min(float(log.pose[:, :2].min()) for log in logs) < 0.03  # against the edge
    fit = fit_table(config, [FitRun("edge", logs)], step_s=TwinWorld(config).step_s)
    for rid, rims in RIMS.items():
        for found, true in zip(fit.wheel_rim[rid], rims, strict=True):
            assert found.value == pytest.approx(true, rel=0.01)


def test_the_fit_finds_each_wheel_the_lag_and_the_latency_of_the_table(fitted):
    _, fit = fitted
    for rid, rims in RIMS.items():
        for found, true in zip(fit.wheel_rim[rid], rims, strict=True):
            assert found.value == pytest.approx(true, rel=0.002)
            assert found.sigma is not None and 0 < found.sigma < 0.002
    assert fit.motor_time_constant_s.value == pytest.approx(LAG_S, abs=0.004)
    assert fit.pose_latency_s.value == pytest.approx(LATENCY_S, abs=0.004)
    assert fit.rms_after_mm < 0.2 < 2.0 < fit.rms_before_mm
    assert fit.runs == ("run-a",) and fit.frame_spacing_s is None  # one frame a round: no gap to see


def test_what_poses_cannot_tell_is_left_out_with_the_reason(fitted):
    _, fit = fitted
    assert "product" in fit.not_identified["robot.wheel_slip"]
    assert "sum" in fit.not_identified["radio.latency_s"]
    # every command was 20 RPM or more: a dead band below that cannot show
    assert fit.motor_dead_band_rpm is None
    assert "does not show" in fit.not_identified["robot.motor_dead_band_rpm"]


def test_the_profile_lays_over_a_scenario_and_replays_the_run_closer(fitted, tmp_path):
    config, fit = fitted
    path = tmp_path / "fitted.toml"
    path.write_text(profile_toml(fit, scenario="test"))
    laid = load_config("hardware_smoke", profile=path)
    for rid, (left, right) in fit.wheel_rim.items():
        unit = laid.robot.units[str(rid)]
        assert unit.motor_gain == pytest.approx((left.value, right.value), abs=1e-5)
        assert unit.wheel_radius_m == (laid.robot.wheel_radius_m, laid.robot.wheel_radius_m)
    assert laid.robot.wheel_slip == 0.0
    assert laid.timing.pose_latency_s == pytest.approx(fit.pose_latency_s.value, abs=1e-5)
    run = table_run(seed=7)  # a run the fit has not seen
    profile = {"units": {str(r): u.model_dump() for r, u in laid.robot.units.items()}}
    fitted_config = table_config(motor_time_constant_s=laid.robot.motor_time_constant_s, **profile)
    fitted_config = fitted_config.model_copy(update={"timing": laid.timing})
    nominal = replay_open_loop(config, run).position_rmse_mm
    refit = replay_open_loop(fitted_config, run).position_rmse_mm
    assert nominal is not None and refit is not None
    assert refit < 0.5 < 5.0 < nominal


def test_runs_that_never_moved_cannot_be_fitted():
    config = table_config()
    still = RobotLog(1, np.arange(60) / FPS, np.zeros((60, 3)), np.zeros((60, 2)))
    with pytest.raises(FitError, match="no robot of still was told to move"):
        fit_table(config, [FitRun("still", [still])], step_s=TwinWorld(config).step_s)
    with pytest.raises(FitError, match="no runs to fit"):
        fit_table(config, [], step_s=0.004)


def run_folder(folder, logs) -> None:
    """A table run's folder as ``arena run`` writes it: its summary, each robot's CSV and the
    radio's wheel frames."""
    import csv

    folder.mkdir()
    (folder / "summary.json").write_text(
        json.dumps(
            {
                "scenario": "fit_test",
                "seed": 0,
                "backend": "hardware",
                "timing": {"configured": {"pose_latency_s": 0.0}},
            }
        )
    )
    frames = []
    for log in logs:
        with (folder / f"robot_{log.robot_id}.csv").open("w", newline="") as handle:
            writer = csv.writer(handle)
            writer.writerow(["t_s", "x_m", "y_m", "heading_unwrapped_rad", "left_rpm", "right_rpm"])
            writer.writerows(np.column_stack([log.t_s, log.pose, log.wheel_rpm]).tolist())
        assert log.frames is not None
        frames += [
            Sent(float(t), log.robot_id, k, float(left), float(right), True)
            for k, (t, (left, right)) in enumerate(zip(log.frames.t_s, log.frames.wheel_rpm, strict=True))
        ]
    write_wheel_frames(folder / WHEEL_FRAMES_CSV, sorted(frames, key=lambda f: f.t_s), started_s=0.0)


@dataclass(frozen=True)
class Sent:
    t_s: float
    robot_id: int
    seq: int
    left_rpm: float
    right_rpm: float
    delivered: bool


SCENARIO = """include = "{base}"
[scenario]
name = "fit_test"
[[scenario.robots]]
id = 1
start_xy_m = [0.25, 0.25]
start_heading_deg = 0.0
[[scenario.robots]]
id = 2
start_xy_m = [0.95, 0.55]
start_heading_deg = 180.0
[backend.twin.robot]
traction_force_n = 1000.0
[radio]
latency_s = 0.004
latency_jitter_s = 0.0
"""


def test_arena_twin_fit_writes_a_profile_that_arena_twin_replay_takes(tmp_path, capsys):
    from arena.cli import main

    scenario = tmp_path / "fit_test.toml"
    scenario.write_text(SCENARIO.format(base=ROOT / "configs" / "arena.toml"))
    run_folder(tmp_path / "run", table_run(seed=1))
    profile = tmp_path / "fitted.toml"
    argv = ["twin", "fit", str(tmp_path / "run"), "--config", str(scenario), "--out", str(profile), "--json"]
    assert main(argv) == 0
    fit = json.loads(capsys.readouterr().out)
    assert fit["out"] == str(profile) and fit["runs"] == [str(tmp_path / "run")]
    assert fit["wheel_rim"]["1"][0]["value"] == pytest.approx(RIMS[1][0], rel=0.002)
    assert main(argv) == 2  # it will not write over the profile
    assert "exists (--force writes over it)" in capsys.readouterr().err
    assert main([*argv[:-1], "--force"]) == 0
    # the run's stack took its poses as fresh: the fit says how old they are, and what to do
    assert (
        f"the runs took their poses as 0 ms old, the table's are 90 ms: lay {profile} over the table's runs"
        in capsys.readouterr().out
    )
    plot, rrd = tmp_path / "replay.png", tmp_path / "replay.rrd"
    replay = ["twin", "replay", str(tmp_path / "run"), "--config", str(scenario), "--json"]
    assert main([*replay, "--profile", str(profile), "--plot", str(plot), "--rrd", str(rrd)]) == 0
    figures = json.loads(capsys.readouterr().out)
    assert figures["open_loop"]["open_loop_position_rmse_mm"] < 0.5
    assert plot.stat().st_size > 10_000 and rrd.stat().st_size > 1_000
    assert main(replay) == 0
    assert json.loads(capsys.readouterr().out)["open_loop"]["open_loop_position_rmse_mm"] > 5.0
    assert main([*replay, "--plot", str(tmp_path / "replay.jpg")]) == 2
    assert "expected a .png file" in capsys.readouterr().err
