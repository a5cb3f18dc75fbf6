"""``arena calibrate board``: a ChArUco board to print, for calibrating a camera's lens."""

from __future__ import annotations

import argparse
from pathlib import Path

from arena.arguments import whole
from arena.errors import UsageError


def configure(calibrate: argparse.ArgumentParser) -> None:
    sub = calibrate.add_subparsers(dest="calibrate_command", required=True, metavar="ACTION")
    board = sub.add_parser("board", help="a printable ChArUco board (PDF at true scale, or PNG)")
    board.add_argument("--out", type=Path, required=True, help="FILE.pdf or FILE.png; FILE.toml beside it")
    board.add_argument(
        "--squares", type=_squares, default=(7, 5), metavar="XxY", help="squares across and down (7x5)"
    )
    board.add_argument("--square", type=float, default=0.030, metavar="M", help="a square's side [m] (0.030)")
    board.add_argument("--marker", type=float, default=0.022, metavar="M", help="a marker's side [m] (0.022)")
    board.add_argument(
        "--dictionary", default="DICT_5X5_100", metavar="NAME", help="ArUco dictionary, as OpenCV names it"
    )
    board.add_argument("--paper", choices=("a4", "letter"), default="a4", help="PDF: the page (a4)")
    board.add_argument("--dpi", type=whole(72, 1200), default=300, help="the raster's dots per inch (300)")
    board.set_defaults(handler=run_board)


def _squares(text: str) -> tuple[int, int]:
    across, _, down = text.lower().partition("x")
    if not (across.isdigit() and down.isdigit()):
        raise argparse.ArgumentTypeError(f"expected squares across x down such as 7x5, got {text!r}")
    return int(across), int(down)


def run_board(args: argparse.Namespace) -> int:
    from arena.calibration.sheet import write_sheet
    from stack.perception.charuco import BoardError, BoardSpec

    try:
        spec = BoardSpec(
            squares_x=args.squares[0],
            squares_y=args.squares[1],
            square_m=args.square,
            marker_m=args.marker,
            dictionary=args.dictionary,
        )
        params = write_sheet(spec, args.out, paper=args.paper, dpi=args.dpi)
    except BoardError as exc:
        raise UsageError(str(exc)) from None
    width, height = (1000 * s for s in spec.size_m)
    print(
        f"wrote {args.out} ({spec.squares_x} x {spec.squares_y} squares of {spec.square_m * 1000:.1f} mm, "
        f"{width:.0f} x {height:.0f} mm, {spec.dictionary}) and {params}"
    )
    return 0
