"""``arena calibrate board`` and ``arena calibrate camera``: a ChArUco board to print, and a
camera's lens measured from views of it (photographs, or a live camera)."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

from arena.arguments import add_profile_argument, positive, whole
from arena.errors import UsageError
from stack.config.paths import DEFAULT_SCENARIO

if TYPE_CHECKING:
    import numpy as np

    from stack.perception.charuco import BoardSpec
    from stack.perception.lens_calibration import BoardView, LensCalibration, Rejection

NO_FRAMES_S = 10.0
"""A live camera that delivers nothing for this long is reported, rather than waited on."""


def configure(calibrate: argparse.ArgumentParser) -> None:
    sub = calibrate.add_subparsers(dest="calibrate_command", required=True, metavar="ACTION")
    board = sub.add_parser("board", help="a printable ChArUco board (PDF at true scale, or PNG)")
    board.add_argument("--out", type=Path, required=True, help="FILE.pdf or FILE.png; FILE.toml beside it")
    _add_board_arguments(board)
    board.add_argument("--paper", choices=("a4", "letter"), default="a4", help="PDF: the page (a4)")
    board.add_argument("--dpi", type=whole(72, 1200), default=300, help="the raster's dots per inch (300)")
    board.set_defaults(handler=run_board)

    camera = sub.add_parser("camera", help="measure a camera's lens from views of the board")
    camera.add_argument("images", nargs="*", type=Path, metavar="IMAGE", help="photographs of the board")
    camera.add_argument(
        "--camera", metavar="SOURCE", help="a live camera instead: index, device, file or URL"
    )
    camera.add_argument(
        "--frames", type=whole(1, 500), default=15, help="live: views to take (15)", metavar="N"
    )
    camera.add_argument("--save", type=Path, metavar="DIR", help="live: keep the views taken, as PNG files")
    _add_board_arguments(camera)
    camera.add_argument("--out", type=Path, metavar="FILE.toml", help="write the camera profile here")
    camera.add_argument("--json", action="store_true", help="print the result as one JSON object")
    camera.add_argument(
        "--config",
        default=DEFAULT_SCENARIO,
        help="live: scenario whose [camera] sets the capture (resolution)",
    )
    add_profile_argument(camera)
    camera.add_argument(
        "--timeout", type=positive, help="live: stop taking views after this many seconds (default: never)"
    )
    camera.set_defaults(handler=run_camera)


def _add_board_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--squares", type=_squares, default=(7, 5), metavar="XxY", help="squares across and down (7x5)"
    )
    parser.add_argument(
        "--square", type=positive, default=0.030, metavar="M", help="a square's side [m] (0.030)"
    )
    parser.add_argument(
        "--marker", type=positive, default=0.022, metavar="M", help="a marker's side [m] (0.022)"
    )
    parser.add_argument(
        "--dictionary", default="DICT_5X5_100", metavar="NAME", help="ArUco dictionary, as OpenCV names it"
    )


def _squares(text: str) -> tuple[int, int]:
    across, _, down = text.lower().partition("x")
    if not (across.isdigit() and down.isdigit()):
        raise argparse.ArgumentTypeError(f"expected squares across x down such as 7x5, got {text!r}")
    return int(across), int(down)


def _board_spec(args: argparse.Namespace) -> BoardSpec:
    from stack.perception.charuco import BoardError, BoardSpec

    try:
        return BoardSpec(
            squares_x=args.squares[0],
            squares_y=args.squares[1],
            square_m=args.square,
            marker_m=args.marker,
            dictionary=args.dictionary,
        )
    except BoardError as exc:
        raise UsageError(str(exc)) from None


def run_board(args: argparse.Namespace) -> int:
    from arena.calibration.sheet import write_sheet
    from stack.perception.charuco import BoardError

    spec = _board_spec(args)
    try:
        params = write_sheet(spec, args.out, paper=args.paper, dpi=args.dpi)
    except BoardError as exc:
        raise UsageError(str(exc)) from None
    width, height = (1000 * s for s in spec.size_m)
    print(
        f"wrote {args.out} ({spec.squares_x} x {spec.squares_y} squares of {spec.square_m * 1000:.1f} mm, "
        f"{width:.0f} x {height:.0f} mm, {spec.dictionary}) and {params}"
    )
    return 0


def run_camera(args: argparse.Namespace) -> int:
    from stack.perception.lens_calibration import BoardFinder, CalibrationError, calibrate

    if bool(args.images) == bool(args.camera):
        raise UsageError("give the board's photographs (IMAGE...) or a live --camera SOURCE, one of the two")
    if args.out is not None and args.out.suffix.lower() != ".toml":
        raise UsageError(f"--out {args.out}: a camera profile is a .toml file")
    finder = BoardFinder(_board_spec(args))
    say = _printer(quiet=args.json)
    if args.images:
        views, rejected, size = _views_from_files(args.images, finder, say)
        measured_from = f"{len(args.images)} images"
    else:
        views, size = _views_from_camera(args, finder, say)
        rejected = []
        measured_from = f"camera {args.camera}"
    if size is None:
        raise UsageError("no image could be read: nothing to calibrate")
    try:
        calibration = calibrate(views, size, rejected)
    except CalibrationError as exc:
        raise UsageError(str(exc)) from None
    if args.out is not None:
        from arena.calibration.profile import write_profile

        try:
            write_profile(calibration, args.out, measured_from)
        except OSError as exc:
            raise UsageError(f"--out {args.out}: cannot write it: {exc.strerror}") from None
    if args.json:
        print(json.dumps(calibration.summary()))
    else:
        _print_result(calibration, args.out, already_said=len(rejected))
    return 0


def _printer(quiet: bool):
    def say(text: str) -> None:
        if not quiet:
            print(text, flush=True)

    return say


def _views_from_files(
    paths: list[Path], finder, say
) -> tuple[list[BoardView], list[Rejection], tuple[int, int] | None]:
    import cv2

    from stack.perception.lens_calibration import Rejection

    views: list[BoardView] = []
    rejected: list[Rejection] = []
    size: tuple[int, int] | None = None
    for path in paths:
        image = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE) if path.is_file() else None
        if image is None:
            why = "no such file" if not path.exists() else "not an image OpenCV can read"
            rejected.append(Rejection(str(path), why))
            say(f"{path}: rejected: {why}")
            continue
        this_size = (image.shape[1], image.shape[0])
        if size is not None and this_size != size:
            why = (
                f"{this_size[0]} x {this_size[1]}, the first view is {size[0]} x {size[1]}: "
                "a lens is measured at one resolution"
            )
            rejected.append(Rejection(str(path), why))
            say(f"{path}: rejected: {why}")
            continue
        size = this_size
        found = finder.find(image, str(path))
        if isinstance(found, Rejection):
            rejected.append(found)
            say(f"{path}: rejected: {found.reason}")
        else:
            views.append(found)
            say(f"{path}: {len(found.image_points)} corners")
    return views, rejected, size


def _views_from_camera(
    args: argparse.Namespace, finder, say
) -> tuple[list[BoardView], tuple[int, int] | None]:
    from arena.calibration.capture import ViewCollector
    from hardware.camera import CameraError, OpenCVCamera
    from stack.config import load_config

    config = load_config(args.config, profile=args.profile)
    if args.save is not None:
        args.save.mkdir(parents=True, exist_ok=True)
    try:
        camera = OpenCVCamera(args.camera, config.camera)
    except CameraError as exc:
        raise UsageError(str(exc)) from None
    collector: ViewCollector | None = None
    started = last_frame = time.monotonic()
    said = ""
    try:
        say(f"hold the board still in view; {args.frames} views wanted (Ctrl-C ends early)")
        while collector is None or len(collector.views) < args.frames:
            now = time.monotonic()
            if args.timeout is not None and now - started > args.timeout:
                say(f"--timeout {args.timeout:g} s reached")
                break
            frame = camera.read()
            if frame is None:
                if now - last_frame > NO_FRAMES_S:
                    raise UsageError(f"camera {args.camera}: no frames for {NO_FRAMES_S:g} s")
                continue
            last_frame = now
            image = frame.image
            if collector is None:
                collector = ViewCollector(finder, (image.shape[1], image.shape[0]))
            view = collector.offer(image, f"view {len(collector.views) + 1:02d}")
            if view is None:
                why = collector.last_rejection.reason if collector.last_rejection else ""
                if why and why != said:
                    say(f"  {why}")
                said = why
                continue
            said = ""
            if args.save is not None:
                _save(args.save, view.name, image)
            missing = collector.coverage().uncovered_parts()
            say(
                f"{view.name} of {args.frames}: {len(view.image_points)} corners; "
                + (f"no view yet at: {', '.join(missing)}" if missing else "every part of the frame covered")
            )
    except KeyboardInterrupt:
        say("interrupted: calibrating from the views taken")
    finally:
        camera.close()
    if collector is None:
        return [], None
    return collector.views, collector.size


def _save(folder: Path, name: str, image: np.ndarray) -> None:
    from arena.run_folders import write_image

    write_image(folder / f"{name.replace(' ', '_')}.png", image)


def _print_result(calibration: LensCalibration, out: Path | None, already_said: int) -> None:
    """The lens, its errors and warnings; the rejections not printed as the views were read."""
    table = calibration.camera_table()
    w, h = calibration.size
    k1, k2, p1, p2, k3 = calibration.dist.tolist()
    print(
        f"lens at {w} x {h}: fx {table['fx']:.2f} px, fy {table['fy']:.2f} px, "
        f"cx {table['cx']:.2f} px, cy {table['cy']:.2f} px"
    )
    print(f"  distortion k1 {k1:.5f}, k2 {k2:.5f}, p1 {p1:.6f}, p2 {p2:.6f}, k3 {k3:.5f}")
    print(
        f"  RMS reprojection error {calibration.rms_px:.3f} px over {calibration.views_used} views "
        f"({len(calibration.rejected)} rejected); corners in {calibration.coverage.fraction:.0%} of the frame"
    )
    for name, error in calibration.view_errors_px.items():
        print(f"  {name}: {error:.3f} px")
    for rejection in calibration.rejected[already_said:]:
        print(f"  {rejection.name}: rejected: {rejection.reason}")
    for warning in calibration.warnings():
        print(f"warning: {warning}", file=sys.stderr)
    if out is not None:
        print(f"wrote {out}: lay it over a scenario with --profile {out}")
