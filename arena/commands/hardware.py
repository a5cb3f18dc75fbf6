"""``arena hardware check``, ``radio``, ``flash`` and ``emulate``: the radio and camera of the real
table checked (:mod:`arena.commands.hardware_check`), the network set up, the robots' firmware
written through their bootloader, and the table emulated."""

from __future__ import annotations

import argparse
import signal
import threading
from pathlib import Path
from typing import TYPE_CHECKING

from arena.arguments import add_profile_argument, non_negative, port, probability, seed
from arena.commands.hardware_check import configure_check
from arena.errors import UsageError
from stack.config.paths import DEFAULT_SCENARIO

if TYPE_CHECKING:
    from hardware.radio_setup import Module


def configure(hardware: argparse.ArgumentParser) -> None:
    sub = hardware.add_subparsers(dest="hardware_command", required=True, metavar="ACTION")

    configure_check(sub)

    radio = sub.add_parser(
        "radio",
        help="find the network through the coordinator, set every module (PAN ID, API mode, baud), "
        "write the robots' addresses",
    )
    radio.add_argument("--serial", metavar="PORT", required=True, help="the coordinator's serial port")
    radio.add_argument(
        "--config",
        default=DEFAULT_SCENARIO,
        help="scenario or TOML file: backend.hardware.xbee.api_mode, backend.hardware.xbee.baud",
    )
    radio.add_argument(
        "--pan-id", type=lambda v: int(v, 16), default=0x1234, help="hex; the reference's 1234"
    )
    radio.add_argument(
        "--write",
        type=Path,
        metavar="FILE",
        help="write [backend.hardware.xbee.addresses] here (lay it over a scenario)",
    )
    radio.add_argument(
        "--pair",
        action="store_true",
        help="turn each robot whose module's node id names no robot, and take the marker that turned",
    )
    radio.add_argument("--camera", metavar="SOURCE", help="the overhead camera, for --pair")
    add_profile_argument(radio)
    radio.set_defaults(handler=run_radio)

    flash = sub.add_parser(
        "flash", help="write the robot's firmware through the Fio v3's bootloader (avrdude)"
    )
    flash.add_argument("--port", default="/dev/ttyACM0", help="the board's USB serial port")
    flash.add_argument(
        "--hex", type=Path, default=Path("firmware/build/robot.hex"), help="the image (make firmware)"
    )
    flash.add_argument(
        "--no-reset",
        action="store_true",
        help="the bootloader already listens (after the reset button): no 1200-baud reset",
    )
    flash.set_defaults(handler=run_flash)

    emulate = sub.add_parser("emulate", help="the twin in real time behind a serial port and an MJPEG stream")
    emulate.add_argument("scenario", nargs="?", default="hardware_smoke", help="name or TOML file")
    emulate.add_argument(
        "--link", type=Path, required=True, help="path of the symbolic link to the serial device"
    )
    emulate.add_argument(
        "--camera-port", type=port, default=8080, help="TCP port of http://127.0.0.1:N/stream.mjpg"
    )
    emulate.add_argument("--escaped", action="store_true", help="API mode with escaped characters (AP = 2)")
    emulate.add_argument("--loss", type=probability, default=0.0, help="probability that a frame is lost")
    emulate.add_argument(
        "--delay", type=non_negative, default=0.002, help="seconds before each transmit status"
    )
    emulate.add_argument("--seed", type=seed, default=0)
    add_profile_argument(emulate)
    emulate.add_argument(
        "--firmware",
        type=Path,
        metavar="ELF",
        help="run every robot on this firmware in simavr (make firmware builds firmware/build/robot.elf)",
    )
    emulate.set_defaults(handler=run_emulate)


def run_radio(args: argparse.Namespace) -> int:
    from digi.xbee.exception import XBeeException
    from serial import SerialException

    from hardware.coordinator_device import CoordinatorDevice
    from hardware.radio_setup import RadioSetupError, bring_up, write_addresses
    from hardware.settings import hardware_settings
    from stack.config import load_config

    if args.pair and args.camera is None:
        raise UsageError("--pair needs --camera SOURCE: the camera sees which robot turned")
    config = load_config(args.config, profile=args.profile)
    baud = hardware_settings(config).xbee.baud
    device = CoordinatorDevice(args.serial, baud)
    try:
        device.open()
    except (XBeeException, SerialException) as exc:
        raise UsageError(f"cannot open the coordinator on {args.serial} at {baud} baud: {exc}") from None
    try:
        coordinator, routers = bring_up(device, config, args.pan_id)
        if args.pair:
            _pair(device, [m for m in routers if m.robot_id is None], args.camera, config)
    except RadioSetupError as exc:
        raise UsageError(str(exc)) from None
    finally:
        device.close()
    print(f"coordinator {coordinator.address64} '{coordinator.node_id}': {_changes(coordinator)}")
    for module in routers:
        who = (
            f"robot {module.robot_id}" if module.robot_id is not None else "unpaired (its NI names no ROBOTn)"
        )
        who += " (paired by the camera)" if module.paired_id is not None else ""
        rssi = f", RSSI {module.rssi_dbm:.0f} dBm" if module.rssi_dbm is not None else ""
        print(f"  {module.address64} '{module.node_id}': {who}{rssi}; {_changes(module)}")
    if not routers:
        print("  no router answered: are the robots on, on the coordinator's channel?")
    if args.write is not None:
        write_addresses(routers, args.write)
        print(f"wrote [backend.hardware.xbee.addresses] to {args.write}")
    return 0 if routers else 1


def _pair(device, unpaired: list[Module], source: str, config) -> None:
    """Turn each unpaired module's robot; the marker that turned is its robot."""
    from hardware.camera import CameraError, OpenCVCamera
    from hardware.radio_pairing import pair
    from stack.perception.pipeline import Perception

    try:
        camera = OpenCVCamera(source, config.camera)
    except CameraError as exc:
        raise UsageError(str(exc)) from None
    try:
        perception = Perception(config)
        for module in unpaired:
            found = pair(device, module.address64, camera, perception)
            module.paired_id = found.robot_id
            turned = (
                ", ".join(f"{rid}: {deg:.0f} deg" for rid, deg in found.turned_deg.items()) or "none seen"
            )
            verdict = f"robot {found.robot_id}" if found.robot_id is not None else "no single marker turned"
            print(f"  pairing {module.address64}: {verdict} (markers turned {turned})")
    finally:
        camera.close()


def pan_id(text: str) -> int:
    try:
        value = int(text, 16)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a hexadecimal PAN ID") from None
    if not 0 <= value <= 0xFFFFFFFFFFFFFFFF:
        raise argparse.ArgumentTypeError(f"{text} does not fit the 64-bit PAN ID")
    return value


def _changes(module: Module) -> str:
    return ", ".join(module.changed) or "as set"


def run_flash(args: argparse.Namespace) -> int:
    from hardware.flashing import FlashError, flash

    try:
        flashed = flash(args.hex, args.port, reset=not args.no_reset)
    except FlashError as exc:
        raise UsageError(str(exc)) from None
    print(f"flashed {args.hex} through {flashed.port}, and verified")
    return 0


def run_emulate(args: argparse.Namespace) -> int:
    from emulation.table import RealTimeTwin
    from hardware.firmware_board import BoardError
    from stack.config import load_config

    config = load_config(args.scenario, profile=args.profile)
    try:
        table = RealTimeTwin(
            config,
            args.link,
            camera_port=args.camera_port,
            escaped=args.escaped,
            loss_prob=args.loss,
            delay_s=args.delay,
            seed=args.seed,
            firmware=args.firmware,
        )
    except (OSError, ValueError, BoardError) as exc:
        raise UsageError(f"cannot start the emulated table: {exc}") from None
    done = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: done.set())
    print(f"serial link: {table.link}", flush=True)
    print(f"camera: {table.url}", flush=True)
    if args.profile is not None:
        robot, latency_s = config.robot, config.timing.pose_latency_s
        print(
            f"built as {args.profile}: {len(robot.units)} robots' own wheels and motors, wheel lag "
            f"{robot.motor_time_constant_s * 1e3:.0f} ms, pose latency {latency_s * 1e3:.0f} ms",
            flush=True,
        )
    if table.fleet is not None:
        print(f"robots on {args.firmware} in simavr", flush=True)
    try:
        while not done.wait(0.2):
            pass
    finally:
        table.close()
        stops = (
            f"the boards at most {table.fleet.max_lag_s * 1e3:.0f} ms behind the wall clock"
            if table.fleet is not None
            else f"{table.world.watchdog_stops} firmware watchdog stops"
        )
        print(
            f"stopped: {table.emulator.transmits} frames received, {table.emulator.lost} lost on purpose, "
            f"{table.emulator.bad_frames} bad frames, {len(table.world.contacts)} contacts, {stops}"
        )
    return 0
