"""System identification recovers the drive parameters a twin run was made with."""

from __future__ import annotations

import json

import numpy as np
import pytest

from arena.cli import main
from stack.metrics.sysid import SysidError, fit_drive
from tests.conftest import build_config
from twin.settings import twin_settings

TRUTHS = [
    # motor lag, dead band, slip, pose latency
    (0.08, 6.0, 0.05, 0.05),
    (0.03, 0.0, 0.0, 0.0),
]


def maze_log(twin_mission, tau, dead, slip, latency, seconds=60.0, units=None):
    config = build_config(
        "maze",
        robot={
            "motor_time_constant_s": tau,
            "motor_dead_band_rpm": dead,
            "wheel_slip": slip,
            "units": units or {},
        },
        timing={"pose_latency_s": latency},
        control={"pid": {"linear_speed_m_s": 0.016}},
    )
    _, mission = twin_mission(config, feedback="truth")
    mission.survey()
    mission.commands.plan_all()
    mission.commands.start_all()
    mission.run(seconds)
    r = mission.snapshot().records
    return config, {
        name: r.column(1, name)
        for name in ("t_s", "x_m", "y_m", "heading_unwrapped_rad", "left_rpm", "right_rpm")
    }


def fit_log(config, log):
    return fit_drive(
        log["t_s"],
        np.column_stack([log["left_rpm"], log["right_rpm"]]),
        np.column_stack([log["x_m"], log["y_m"]]),
        log["heading_unwrapped_rad"],
        wheel_radius_m=config.robot.wheel_radius_m,
        wheel_base_m=config.robot.wheel_base_m,
    )


@pytest.mark.parametrize(("tau", "dead", "slip", "latency"), TRUTHS)
def test_a_twin_run_gives_back_its_own_parameters(twin_mission, tau, dead, slip, latency):
    config, log = maze_log(twin_mission, tau, dead, slip, latency)
    fit = fit_log(config, log)
    assert fit.motor_time_constant_s == pytest.approx(tau, rel=0.1)
    assert fit.motor_dead_band_rpm == pytest.approx(dead, abs=1.0)
    assert fit.wheel_slip == pytest.approx(slip, abs=0.01)
    # the latency seen is the pose's age and the radio's (4 ms and up to 2 ms of jitter), each
    # delivery on the next physics step (1/240 s)
    radio = config.radio.latency_s + config.radio.latency_jitter_s / 2
    assert (
        latency + radio - 0.002 < fit.latency_s < latency + radio + 2 * twin_settings(config).physics.step_s
    )


def test_unequal_wheels_are_fitted_wheel_by_wheel(twin_mission):
    units = {"1": {"wheel_radius_m": [0.0158, 0.0163], "motor_gain": [1.02, 0.97]}}
    config, log = maze_log(twin_mission, 0.05, 0.0, 0.03, 0.0, units=units)
    fit = fit_log(config, log)
    # each wheel's rim: its radius over the nominal 16 mm, times its motor's gain, less the slip
    truth = np.array([0.0158 / 0.016 * 1.02, 0.0163 / 0.016 * 0.97]) * (1 - 0.03)
    assert fit.wheel_gain == pytest.approx(truth, abs=0.004)
    assert fit.motor_gain == pytest.approx(truth / truth.mean(), abs=0.004)
    assert fit.motor_time_constant_s == pytest.approx(0.05, rel=0.1)


def test_a_log_with_no_motion_is_refused():
    t = np.arange(100) * 0.03
    still = np.zeros((100, 2))
    with pytest.raises(SysidError, match="hardly moved"):
        fit_drive(t, still, still + 0.5, np.zeros(100), wheel_radius_m=0.016, wheel_base_m=0.05)


def test_the_command_prints_config_lines_and_refuses_bad_logs(twin_mission, tmp_path, capsys):
    import csv

    _, log = maze_log(twin_mission, 0.05, 0.0, 0.0, 0.0, seconds=30.0)
    path = tmp_path / "robot_1.csv"
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(list(log))
        writer.writerows(zip(*log.values(), strict=True))
    assert main(["sysid", str(path), "--config", "maze"]) == 0
    printed = capsys.readouterr().out
    lines = printed.splitlines()
    assert lines[1] == "[robot]"
    name, value = lines[2].split(" = ")
    assert name == "motor_time_constant_s" and float(value) == pytest.approx(0.05, rel=0.1)
    assert "[robot.units.1]" in lines
    gains = lines[lines.index("[robot.units.1]") + 1]
    assert gains.startswith("motor_gain = [") and all(
        float(g) == pytest.approx(1.0, abs=0.01) for g in gains.split("[")[1].rstrip("]").split(", ")
    )
    # the run's folder stands for its robot logs; --json gives the fleet and each robot
    assert main(["sysid", str(tmp_path), "--config", "maze", "--json"]) == 0
    fitted = json.loads(capsys.readouterr().out)
    assert set(fitted["robots"]) == {"1"} and fitted["fleet"]["wheel_slip"] == pytest.approx(0.0, abs=0.01)
    assert fitted["robots"]["1"]["motor_gain"] == pytest.approx([1.0, 1.0], abs=0.01)
    broken = tmp_path / "broken.csv"
    broken.write_text("t_s,x_m\n0,0\n")
    assert main(["sysid", str(broken)]) == 2
    assert (
        "broken.csv: not a robot log: no column y_m, heading_unwrapped_rad, left_rpm, right_rpm"
        in capsys.readouterr().err
    )
    garbled = tmp_path / "garbled.csv"
    garbled.write_text(path.read_text().replace("\n1", "\nx1", 1))
    assert main(["sysid", str(garbled)]) == 2
    assert "garbled.csv:" in capsys.readouterr().err
