"""``arena sysid ROBOT_CSV... | RUN_FOLDER``: fit each robot's motor lag, dead band, latency and
wheel gains from a run's logs (``robot_<id>.csv`` of ``arena run``, on the twin or the table),
and print the config lines that calibrate the twin to the fleet: ``[robot]`` from the robots'
median, ``[robot.units.<id>]`` for what sets each robot apart."""

from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path
from typing import TYPE_CHECKING

from arena.errors import UsageError
from run.run_logs import RunLogError, read_robot_csv, robot_csvs
from stack.config.paths import DEFAULT_SCENARIO

if TYPE_CHECKING:
    from stack.metrics.sysid import DriveFit


def configure(sysid: argparse.ArgumentParser) -> None:
    sysid.add_argument(
        "logs", nargs="+", type=Path, metavar="LOG", help="a run's robot_<id>.csv files, or its folder"
    )
    sysid.add_argument(
        "--config", default=DEFAULT_SCENARIO, help="scenario whose robot geometry to use (wheel radius, base)"
    )
    sysid.add_argument("--json", action="store_true", help="print the fit as one JSON object")
    sysid.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from stack.config import load_config
    from stack.metrics.sysid import SysidError

    robot = load_config(args.config).robot
    fits: list[tuple[int | None, Path, DriveFit]] = []
    try:
        logs = robot_csvs(args.logs)
        for robot_id, path in logs:
            fits.append((robot_id, path, _fit(path, robot)))
    except RunLogError as exc:
        raise UsageError(str(exc)) from None
    except SysidError as exc:
        raise UsageError(f"{path}: {exc}") from None
    fleet = {
        name: statistics.median(getattr(fit, name) for _, _, fit in fits)
        for name in ("motor_time_constant_s", "motor_dead_band_rpm", "wheel_slip", "latency_s")
    }
    if args.json:
        robots = {str(rid if rid is not None else path.name): fit.as_json() for rid, path, fit in fits}
        print(json.dumps({"fleet": {k: round(v, 6) for k, v in fleet.items()}, "robots": robots}))
        return 0
    names = ", ".join(str(path) for _, path, _ in fits)
    print(f"# fitted on {names}; [robot] is the robots' median")
    print("[robot]")
    print(f"motor_time_constant_s = {fleet['motor_time_constant_s']:.4f}")
    print(f"motor_dead_band_rpm = {fleet['motor_dead_band_rpm']:.2f}")
    print(f"wheel_slip = {fleet['wheel_slip']:.4f}")
    print(f"# latency {fleet['latency_s']:.4f} s from command to motion seen in a pose: radio, on-board loop")
    print("# and the pose's age; timing.pose_latency_s is this less radio.latency_s and half its jitter")
    for robot_id, path, fit in fits:
        # a wheel's rim speed: nominal radius x motor_gain x (1 - the fleet's slip)
        grip = 1.0 - fleet["wheel_slip"]
        left, right = (gain / grip for gain in fit.wheel_gain)
        print()
        print(
            f"# {path.name}: {fit.samples} pose updates, rms misfit {fit.rms_error_rpm:.2f} RPM; its own lag "
            f"{fit.motor_time_constant_s:.4f} s, dead band {fit.motor_dead_band_rpm:.2f} RPM"
        )
        if robot_id is None:
            print("# (not named robot_<id>.csv: the lines below are for the robot it logged)")
        print(f"[robot.units.{robot_id if robot_id is not None else 'ID'}]")
        print(f"motor_gain = [{left:.4f}, {right:.4f}]")
    return 0


def _fit(path: Path, robot) -> DriveFit:
    import numpy as np

    from stack.metrics.sysid import fit_drive

    log = {name: np.array(values) for name, values in read_robot_csv(path).items()}
    return fit_drive(
        log["t_s"],
        np.column_stack([log["left_rpm"], log["right_rpm"]]),
        np.column_stack([log["x_m"], log["y_m"]]),
        log["heading_unwrapped_rad"],
        wheel_radius_m=robot.wheel_radius_m,
        wheel_base_m=robot.wheel_base_m,
    )
