"""``arena sysid ROBOT_CSV``: fit a robot's motor lag, dead band, latency and wheel slip from a
run's log (``robot_<id>.csv`` of ``arena run``, on the twin or the table), and print the
config lines that calibrate the twin to it."""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

from arena.errors import UsageError
from stack.config.paths import DEFAULT_SCENARIO

NEEDED = ("t_s", "x_m", "y_m", "heading_unwrapped_rad", "left_rpm", "right_rpm")


def configure(sysid: argparse.ArgumentParser) -> None:
    sysid.add_argument("csv", type=Path, help="a run's robot_<id>.csv")
    sysid.add_argument(
        "--config", default=DEFAULT_SCENARIO, help="scenario whose robot geometry to use (wheel radius, base)"
    )
    sysid.add_argument("--json", action="store_true", help="print the fit as one JSON object")
    sysid.set_defaults(handler=run)


def read_log(path: Path) -> dict[str, list[float]]:
    try:
        with path.open(newline="", encoding="utf-8") as handle:
            reader = csv.DictReader(handle)
            missing = [c for c in NEEDED if c not in (reader.fieldnames or [])]
            if missing:
                raise UsageError(f"{path}: not a robot log: no column {', '.join(missing)}")
            columns: dict[str, list[float]] = {c: [] for c in NEEDED}
            for line, row in enumerate(reader, start=2):
                try:
                    for c in NEEDED:
                        columns[c].append(float(row[c]))
                except (TypeError, ValueError):
                    raise UsageError(
                        f"{path}:{line}: not a number in the columns {', '.join(NEEDED)}"
                    ) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise UsageError(f"{path}: cannot read the log: {exc}") from None
    return columns


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from stack.config import load_config
    from stack.metrics.sysid import SysidError, fit_drive

    robot = load_config(args.config).robot
    log = {name: np.array(values) for name, values in read_log(args.csv).items()}
    try:
        fit = fit_drive(
            log["t_s"],
            np.column_stack([log["left_rpm"], log["right_rpm"]]),
            np.column_stack([log["x_m"], log["y_m"]]),
            log["heading_unwrapped_rad"],
            wheel_radius_m=robot.wheel_radius_m,
            wheel_base_m=robot.wheel_base_m,
        )
    except SysidError as exc:
        raise UsageError(f"{args.csv}: {exc}") from None
    if args.json:
        print(json.dumps(fit.as_json()))
        return 0
    print(f"# fitted on {fit.samples} pose updates of {args.csv}, rms misfit {fit.rms_error_rpm:.2f} RPM")
    print("[robot]")
    print(f"motor_time_constant_s = {fit.motor_time_constant_s:.4f}")
    print(f"motor_dead_band_rpm = {fit.motor_dead_band_rpm:.2f}")
    print(f"wheel_slip = {fit.wheel_slip:.4f}")
    print(f"# latency {fit.latency_s:.4f} s from command to motion seen in a pose: radio, on-board loop")
    print("# and the pose's age; timing.pose_latency_s is this less radio.latency_s and half its jitter")
    return 0
