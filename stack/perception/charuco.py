"""The ChArUco board a camera is calibrated with: its layout, and the board as an image.

A ChArUco board is a chessboard whose white squares hold ArUco markers: the
markers say which corner is which, so a view that shows only part of the
board still gives corners with known board coordinates (OpenCV's
``CharucoDetector``). Sizes are in metres; the dictionary is named as OpenCV
names it. The default dictionary is not the table's (``DICT_ARUCO_ORIGINAL``),
so that a board on the table is never read as robots.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import cv2
import numpy as np


class BoardError(ValueError):
    """A board that cannot be made as asked; the message says why."""


DICTIONARIES = tuple(
    name
    for name in dir(cv2.aruco)
    if name.startswith("DICT_") and isinstance(getattr(cv2.aruco, name), int) and "APRILTAG" not in name
)
"""The ArUco dictionaries OpenCV offers, by its names."""


@dataclass(frozen=True)
class BoardSpec:
    squares_x: int = 7
    squares_y: int = 5
    square_m: float = 0.030
    """Side of one chessboard square [m]."""
    marker_m: float = 0.022
    """Side of the ArUco marker inside a white square [m]."""
    dictionary: str = "DICT_5X5_100"

    def __post_init__(self) -> None:
        if self.squares_x < 3 or self.squares_y < 3:
            raise BoardError(f"a board needs at least 3 x 3 squares, got {self.squares_x} x {self.squares_y}")
        if not (math.isfinite(self.square_m) and 0 < self.square_m <= 0.5):
            raise BoardError(f"the square must be from 0 to 0.5 m, got {self.square_m} m")
        if not (0 < self.marker_m < self.square_m):
            raise BoardError(
                f"the marker ({self.marker_m} m) must be smaller than the square ({self.square_m} m)"
            )
        if self.dictionary not in DICTIONARIES:
            raise BoardError(f"unknown dictionary {self.dictionary!r}: OpenCV has {', '.join(DICTIONARIES)}")
        markers = (self.squares_x * self.squares_y) // 2
        size = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, self.dictionary)).bytesList.shape[0]
        if markers > size:
            raise BoardError(
                f"{self.dictionary} has {size} markers; "
                f"a {self.squares_x} x {self.squares_y} board needs {markers}"
            )

    @property
    def size_m(self) -> tuple[float, float]:
        """The board's width and height [m]."""
        return self.squares_x * self.square_m, self.squares_y * self.square_m

    @property
    def inner_corners(self) -> int:
        """The chessboard corners a view of the whole board gives."""
        return (self.squares_x - 1) * (self.squares_y - 1)

    def board(self) -> cv2.aruco.CharucoBoard:
        dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, self.dictionary))
        return cv2.aruco.CharucoBoard(
            (self.squares_x, self.squares_y), self.square_m, self.marker_m, dictionary
        )

    def image(self, px_per_m: float) -> np.ndarray:
        """The board alone, as printed, at about ``px_per_m`` (uint8, one channel): a whole
        number of pixels per square (:meth:`square_px`), so every square is the same size."""
        side = self.square_px(px_per_m)
        size = (self.squares_x * side, self.squares_y * side)
        return self.board().generateImage(size, marginSize=0, borderBits=1)

    def square_px(self, px_per_m: float) -> int:
        """The pixels of one square in :meth:`image` at ``px_per_m``."""
        return max(round(self.square_m * px_per_m), 4)

    def as_dict(self) -> dict[str, int | float | str]:
        return asdict(self)
