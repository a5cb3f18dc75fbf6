"""A ChArUco board to print: a PDF page at true scale, or a PNG at a stated resolution, and the
board's parameters written beside it (``board.toml`` for ``board.pdf``).

The PDF places the board's raster in a box of exactly its size on an A4 or
Letter page (landscape when the board is wider than tall), with the
parameters and the size a square must measure printed under it: print at
100 %, never "fit to page", and measure a square before trusting it.
"""

from __future__ import annotations

from pathlib import Path

from stack.perception.charuco import BoardError, BoardSpec

PAPERS_MM = {"a4": (210.0, 297.0), "letter": (215.9, 279.4)}
MARGIN_MM = 12.0
CAPTION_MM = 14.0
"""Room under the board for its caption."""
MM_PER_INCH = 25.4
PLACEMENT_DPI = 7200
"""The PDF's grid for placing the board (matplotlib snaps an image's box to it): 1/7200 inch,
so the printed board is its size to a few micrometres."""


def parameters_path(out: Path) -> Path:
    return out.with_suffix(".toml")


def write_sheet(spec: BoardSpec, out: Path, *, paper: str = "a4", dpi: int = 300) -> Path:
    """The board at ``out`` (.pdf or .png) and its parameters beside it; returns that file."""
    suffix = out.suffix.lower()
    if suffix not in (".pdf", ".png"):
        raise BoardError(f"{out}: the board is written as .pdf or .png, not {out.suffix or 'no suffix'}")
    if not 72 <= dpi <= 1200:
        raise BoardError(f"--dpi must be from 72 to 1200, got {dpi}")
    image = spec.image(dpi / MM_PER_INCH * 1000)
    out.parent.mkdir(parents=True, exist_ok=True)
    if suffix == ".png":
        from PIL import Image

        # A whole number of pixels per square: the resolution written is the one at which
        # they print at their true size (PNG stores it as pixels per metre).
        true_dpi = spec.square_px(dpi / MM_PER_INCH * 1000) / spec.square_m * MM_PER_INCH / 1000
        Image.fromarray(image).save(out, dpi=(true_dpi, true_dpi))
    else:
        _pdf(spec, image, out, paper)
    params = parameters_path(out)
    params.write_text(_parameters_toml(spec, out), encoding="utf-8")
    return params


def page_mm(spec: BoardSpec, paper: str) -> tuple[float, float]:
    """The page (width, height) [mm] the board goes on: portrait or landscape, whichever fits
    a wide board; a board too big for the paper is refused, saying by how much."""
    if paper not in PAPERS_MM:
        raise BoardError(f"unknown paper {paper!r}: expected {', '.join(PAPERS_MM)}")
    short, long = PAPERS_MM[paper]
    width_mm, height_mm = (1000 * s for s in spec.size_m)
    page = (long, short) if width_mm > height_mm else (short, long)
    room = (page[0] - 2 * MARGIN_MM, page[1] - 2 * MARGIN_MM - CAPTION_MM)
    if width_mm > room[0] or height_mm > room[1]:
        raise BoardError(
            f"a {width_mm:.0f} x {height_mm:.0f} mm board does not fit {paper} "
            f"({room[0]:.0f} x {room[1]:.0f} mm inside the margins): use smaller squares or fewer"
        )
    return page


def _pdf(spec: BoardSpec, image, out: Path, paper: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    page_w, page_h = page_mm(spec, paper)
    width_mm, height_mm = (1000 * s for s in spec.size_m)
    left = (page_w - width_mm) / 2
    bottom = MARGIN_MM + CAPTION_MM + (page_h - 2 * MARGIN_MM - CAPTION_MM - height_mm) / 2
    figure = plt.figure(figsize=(page_w / MM_PER_INCH, page_h / MM_PER_INCH))
    axes = figure.add_axes((left / page_w, bottom / page_h, width_mm / page_w, height_mm / page_h))
    axes.imshow(image, cmap="gray", vmin=0, vmax=255, interpolation="none", aspect="auto")
    axes.set_axis_off()
    figure.text(
        0.5,
        (MARGIN_MM + CAPTION_MM / 2) / page_h,
        f"ChArUco {spec.squares_x} x {spec.squares_y}, {spec.dictionary}: a square must measure "
        f"{spec.square_m * 1000:.1f} mm, a marker {spec.marker_m * 1000:.1f} mm. "
        "Print at 100 % (no fit to page) and measure.",
        ha="center",
        va="center",
        fontsize=8,
    )
    figure.savefig(out, format="pdf", dpi=PLACEMENT_DPI)
    plt.close(figure)


def _parameters_toml(spec: BoardSpec, out: Path) -> str:
    lines = [
        f"# The ChArUco board printed as {out.name} (arena calibrate board)",
        "[board]",
    ]
    for key, value in spec.as_dict().items():
        lines.append(f'{key} = "{value}"' if isinstance(value, str) else f"{key} = {value}")
    return "\n".join(lines) + "\n"
