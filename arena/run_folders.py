"""What a command checks of where it will write before any work starts: that ``--out`` holds
nothing else, output folders and image files."""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

from arena.errors import UsageError

if TYPE_CHECKING:
    import numpy as np


def check_empty_out(out: Path, hint: str) -> None:
    """Refuse an ``--out`` that is a file, or a folder that holds files already; ``hint`` says
    what the user can do instead."""
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out {out}: not a folder")
    if out.is_dir() and any(out.iterdir()):
        raise UsageError(f"--out {out}: the folder holds files of another run ({hint})")


IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")


def output_folder(path: Path, option: str) -> Path:
    """Make ``path`` (and its parents) a folder to write into, before any work; a file in the
    way or a place that cannot be written is one line naming ``option``."""
    if path.exists() and not path.is_dir():
        raise UsageError(f"{option} {path}: a file, not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"{option} {path}: cannot make the folder ({exc.strerror})") from None
    if not os.access(path, os.W_OK):
        raise UsageError(f"{option} {path}: the folder cannot be written")
    return path


def image_file(path: Path, option: str) -> Path:
    """Check an image file to write, before any work: a known image type, not a folder, in a
    folder that can be written (made if need be)."""
    if path.suffix.lower() not in IMAGE_SUFFIXES:
        raise UsageError(f"{option} {path}: expected an image file name ({', '.join(IMAGE_SUFFIXES)})")
    if path.is_dir():
        raise UsageError(f"{option} {path}: a folder, not an image file")
    try:
        output_folder(path.parent, "its folder")
    except UsageError as exc:
        raise UsageError(f"{option} {path}: {exc}") from None
    return path


def write_image(path: Path, image: np.ndarray) -> None:
    """Write an image, or raise OSError saying it could not be (OpenCV only returns False)."""
    import cv2

    if not cv2.imwrite(str(path), image):
        raise OSError(f"{path}: could not write the image")
