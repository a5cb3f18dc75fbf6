"""``arena hardware check``: the real table's radio (every configured robot pinged, its battery
read) and its camera (the table calibrated through the configured lens, and the lens checked
against the table's edges)."""

from __future__ import annotations

import argparse
import time
from typing import TYPE_CHECKING

from arena.arguments import add_profile_argument, positive
from arena.errors import UsageError
from stack.config.paths import DEFAULT_SCENARIO

if TYPE_CHECKING:
    from stack.messages import BatteryReading


def configure_check(actions: argparse._SubParsersAction) -> None:
    check = actions.add_parser(
        "check",
        help="the radio (ping every configured robot, read batteries) and the camera (calibrate the table)",
    )
    check.add_argument("--serial", metavar="PORT", help="the coordinator's serial port")
    check.add_argument(
        "--camera", metavar="SOURCE", help="the overhead camera: index, device, file or stream URL"
    )
    check.add_argument(
        "--config",
        default=DEFAULT_SCENARIO,
        help="scenario or TOML file with backend.hardware.xbee.addresses",
    )
    add_profile_argument(check)
    check.add_argument("--wait", type=positive, default=1.0, help="seconds to wait for the answers")
    check.set_defaults(handler=run_check)


FRAME_TRIES = 10
"""Reads (each waiting up to the camera's frame timeout) before a silent camera is reported."""
EDGE_FIT_MM = 1.0
"""The table's edges farther than this from where its calibration puts them mean a lens the
camera config does not describe (or a reference marker moved)."""


def run_check(args: argparse.Namespace) -> int:
    from stack.config import load_config

    if args.serial is None and args.camera is None:
        raise UsageError("give --serial PORT, --camera SOURCE, or both: there is nothing else to check")
    config = load_config(args.config, profile=args.profile)
    failed = 0
    if args.camera is not None:
        failed += _check_camera(args.camera, config)
    if args.serial is not None:
        failed += _check_radio(args, config)
    return 1 if failed else 0


def _check_camera(source: str, config) -> int:
    """One frame: the reference markers seen, the table calibrated through the configured lens,
    and how well the markers' corners fit it. Returns 1 when the table cannot be calibrated."""
    import cv2
    import numpy as np

    from hardware.camera import CameraError, OpenCVCamera
    from stack.camera import Lens
    from stack.markers import reference_marker_corners
    from stack.perception.pipeline import Perception
    from stack.perception.table_edges import edge_misfit_mm

    try:
        camera = OpenCVCamera(source, config.camera)
    except CameraError as exc:
        raise UsageError(str(exc)) from None
    try:
        frame = None
        for _ in range(FRAME_TRIES):
            frame = camera.read()
            if frame is not None:
                break
    finally:
        camera.close()
    if frame is None:
        raise UsageError(f"camera {source}: no frame in {FRAME_TRIES * camera.frame_timeout_s:g} s")
    h, w = frame.image.shape[:2]
    (fx, fy), (cx, cy) = config.camera.focal_px(), config.camera.principal_point_px()
    lens = "distorting" if Lens(config.camera).distorted else "without distortion"
    print(
        f"camera {source}: {w} x {h} frames; the config's lens: fx {fx:.1f}, fy {fy:.1f}, "
        f"cx {cx:.1f}, cy {cy:.1f} px, {lens}"
    )
    if (w, h) != (config.camera.width_px, config.camera.height_px):
        print(
            f"  warning: the config's camera is {config.camera.width_px} x {config.camera.height_px}; "
            "a lens is measured at one resolution"
        )
    perception = Perception(config)
    observation = perception.process(frame, obstacles=False)
    reference = reference_marker_corners(config)
    seen = sorted(i for i in reference if i in observation.markers_px)
    print(f"  reference markers {len(seen)}/{len(reference)} ({', '.join(map(str, seen)) or 'none'})")
    if not observation.calibrated:
        print("  the table is NOT calibrated: at least two reference markers must be in view")
        return 1
    fitted = perception.calibration.to_table(np.concatenate([observation.markers_px[i] for i in seen]))
    misfit_mm = np.linalg.norm(fitted - np.concatenate([reference[i] for i in seen]), axis=1) * 1e3
    print(
        f"  table calibrated: the markers' corners fit it to {np.sqrt(np.mean(misfit_mm**2)):.2f} mm RMS "
        f"(worst {misfit_mm.max():.2f} mm); {len(observation.robots)} robots in view"
    )
    gray = frame.image if frame.image.ndim == 2 else cv2.cvtColor(frame.image, cv2.COLOR_BGR2GRAY)
    table = config.table
    edges_mm = edge_misfit_mm(gray, perception.calibration, table.width_m, table.height_m)
    found = edges_mm[np.isfinite(edges_mm)]
    if len(found) == 0:
        print("  the table's edges are not in view: the lens is not checked")
        return 0
    print(
        f"  the table's edges lie within {np.median(found):.2f} mm (median; worst {found.max():.2f} mm) of "
        f"where the calibration puts them ({len(found)} of {len(edges_mm)} samples seen)"
    )
    if found.max() > EDGE_FIT_MM:
        print(
            f"  warning: an edge {found.max():.1f} mm off: the lens bends the table more than the config "
            "says; measure it (arena calibrate camera) and pass its profile (--profile FILE)"
        )
    return 0


def _check_radio(args: argparse.Namespace, config) -> int:
    from hardware.settings import hardware_settings
    from hardware.xbee_radio import RadioError, XBeeRadio

    try:
        radio = XBeeRadio(args.serial, config.radio, hardware_settings(config).xbee)
    except RadioError as exc:
        raise UsageError(str(exc)) from None
    try:
        device = radio.device
        print(
            f"coordinator on {args.serial}: address {device.get_64bit_addr()}, firmware "
            f"{device.get_firmware_version().hex()}, hardware {device.get_hardware_version()}, "
            f"PAN ID {device.get_pan_id().hex().lstrip('0') or '0'}, node '{device.get_node_id()}'"
        )
        batteries: dict[int, BatteryReading] = {}
        rssi = {}
        in_scenario = {r.id for r in config.scenario.robots}
        # the scenario's robots (all of backend.hardware.xbee.addresses when it names none): a robot of the
        # table that is not in this scenario may well be switched off
        checked = sorted(r for r in radio.remotes if not in_scenario or r in in_scenario)
        for robot_id in checked:
            radio.ping(robot_id)
            radio.request_battery(robot_id)
            deadline = time.monotonic() + args.wait
            while time.monotonic() < deadline and (
                robot_id not in batteries or radio.stats[robot_id].last_pong_s is None
            ):
                for answer in radio.poll().batteries:
                    batteries[answer.robot_id] = answer
                time.sleep(0.01)
            if robot_id in batteries:
                rssi[robot_id] = radio.rssi_dbm()  # of the reply just received
        empty, full = config.robot.battery.empty_v, config.robot.battery.full_v
        unreachable = 0
        for robot_id in checked:
            stats = radio.stats[robot_id]
            reading = batteries.get(robot_id)
            reachable = stats.last_pong_s is not None
            unreachable += not reachable
            battery = (
                f"{reading.volts:.2f} V ({reading.percent(empty, full):.0f} %)"
                if reading
                else "no battery reply"
            )
            if rssi.get(robot_id) is not None:
                battery += f", RSSI {rssi[robot_id]:.0f} dBm"
            print(
                f"  robot {robot_id} ({hardware_settings(config).xbee.addresses[str(robot_id)]}): "
                f"{'reachable' if reachable else 'UNREACHABLE'}, "
                f"{stats.delivered}/{stats.sent} frames delivered, "
                f"{stats.retries} retries, {battery}"
            )
        skipped = sorted(set(radio.remotes) - set(checked))
        if skipped:
            listed = ", ".join(map(str, skipped))
            print(f"  robots {listed}: in backend.hardware.xbee.addresses, not in the scenario: not checked")
        return 1 if unreachable else 0
    finally:
        radio.close()
