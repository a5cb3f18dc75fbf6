"""A camera's lens measured from views of a ChArUco board: OpenCV's model (fx, fy, cx, cy;
k1, k2, p1, p2, k3), fitted by ``cv2.calibrateCamera`` to the corners OpenCV's
``CharucoDetector`` finds.

What this adds to OpenCV's two calls is what an operator needs to trust the
result: each unusable view is set aside with the reason (no board, a board of
another dictionary, too few corners, corners on one line, a view that does
not fit the others), each view's reprojection error is reported, and so is
how much of the frame the corners covered. A lens is measured by what it does
at the frame's edges and corners; a calibration that never saw them
extrapolates there, so uncovered corners are named.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from stack.perception.charuco import BoardSpec

MIN_CORNERS = 8
"""Corners a view needs: fewer barely constrain the board's pose (six numbers) and the lens."""
MIN_VIEWS = 5
"""Views a calibration needs at all; :data:`ENOUGH_VIEWS` are what it wants."""
ENOUGH_VIEWS = 12
OUTLIER_FACTOR = 3.0
"""A view whose reprojection error is this many times the median's (and above
:data:`OUTLIER_FLOOR_PX`) does not fit the others, and is left out."""
OUTLIER_FLOOR_PX = 0.5
ENOUGH_MARKERS = 4
"""Markers that, seen without a corner between them, mean a board of another layout."""
GRID = (4, 3)
"""Parts of the frame (across, down) whose coverage is reported."""
HINT_DICTIONARIES = ("DICT_4X4_50", "DICT_5X5_100", "DICT_6X6_250", "DICT_7X7_1000", "DICT_ARUCO_ORIGINAL")
"""Dictionaries looked for when a view shows no board, to say a wrong --dictionary."""
COLUMN_NAMES = ("left", "centre-left", "centre-right", "right")
ROW_NAMES = ("top", "middle", "bottom")
CORNER_PARTS = {
    (0, 0): "top-left",
    (GRID[0] - 1, 0): "top-right",
    (0, GRID[1] - 1): "bottom-left",
    (GRID[0] - 1, GRID[1] - 1): "bottom-right",
}


class CalibrationError(ValueError):
    """The views cannot give a calibration; the message says why in one line."""


@dataclass(frozen=True)
class BoardView:
    """The board's corners found in one view."""

    name: str
    image_points: np.ndarray
    """(N, 2) float32 pixels."""
    object_points: np.ndarray
    """(N, 3) float32 board metres (z = 0)."""


@dataclass(frozen=True)
class Rejection:
    name: str
    reason: str


class BoardFinder:
    """Finds a board's corners in views, or says why a view is of no use."""

    def __init__(self, spec: BoardSpec) -> None:
        self.spec = spec
        self._board = spec.board()
        self._detector = cv2.aruco.CharucoDetector(self._board)

    def find(self, image: np.ndarray, name: str) -> BoardView | Rejection:
        gray = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
        corners, ids, _, marker_ids = self._detector.detectBoard(gray)
        found = 0 if ids is None else len(ids)
        if found == 0:
            return Rejection(name, self._why_no_board(gray, marker_ids))
        if found < MIN_CORNERS:
            return Rejection(
                name, f"only {found} board corners (at least {MIN_CORNERS}): show more of the board"
            )
        object_points, image_points = self._board.matchImagePoints(corners, ids)  # type: ignore[call-overload]
        object_points = object_points.reshape(-1, 3).astype(np.float32)
        if _on_one_line(object_points[:, :2]):
            return Rejection(name, f"the {found} corners found lie on one line of the board: show more of it")
        return BoardView(name, image_points.reshape(-1, 2).astype(np.float32), object_points)

    def _why_no_board(self, gray: np.ndarray, marker_ids: np.ndarray | None) -> str:
        spec = self.spec
        if marker_ids is not None and len(marker_ids):
            markers = (spec.squares_x * spec.squares_y) // 2
            highest = int(marker_ids.max())
            if highest >= markers:
                return (
                    f"a marker of id {highest}, but a {spec.squares_x} x {spec.squares_y} board has ids "
                    f"up to {markers - 1}: check --squares"
                )
            if len(marker_ids) >= ENOUGH_MARKERS:
                return (
                    f"{len(marker_ids)} markers of {spec.dictionary} but no corners of a "
                    f"{spec.squares_x} x {spec.squares_y} board between them: check --squares"
                )
            return f"only {len(marker_ids)} of the board's markers and no corners: show more of the board"
        for other in HINT_DICTIONARIES:
            if other == spec.dictionary:
                continue
            dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, other))
            _, ids, _ = cv2.aruco.ArucoDetector(dictionary).detectMarkers(gray)
            if ids is not None and len(ids) >= 2:
                return f"no board of {spec.dictionary}, but {len(ids)} markers of {other}: check --dictionary"
        return "no board found"


def _on_one_line(points: np.ndarray) -> bool:
    """Whether board points (exact board metres) span no area: the view's pose, and with it
    the lens, is then not determined."""
    smallest = np.linalg.svd(points - points.mean(axis=0), compute_uv=False)[-1]
    return bool(smallest < 1e-6)


@dataclass(frozen=True)
class Coverage:
    """Which parts of the frame (a :data:`GRID`) the views' corners fell in."""

    covered: frozenset[tuple[int, int]]

    @classmethod
    def of(cls, views: list[BoardView], size: tuple[int, int]) -> Coverage:
        cells: set[tuple[int, int]] = set()
        w, h = size
        for view in views:
            cols = np.clip((view.image_points[:, 0] / w * GRID[0]).astype(int), 0, GRID[0] - 1)
            rows = np.clip((view.image_points[:, 1] / h * GRID[1]).astype(int), 0, GRID[1] - 1)
            cells.update(zip(cols.tolist(), rows.tolist(), strict=True))
        return cls(frozenset(cells))

    @property
    def fraction(self) -> float:
        return len(self.covered) / (GRID[0] * GRID[1])

    @property
    def uncovered_corners(self) -> list[str]:
        return [name for cell, name in CORNER_PARTS.items() if cell not in self.covered]

    def uncovered_parts(self) -> list[str]:
        """Every part of the frame no corner fell in, named for an operator."""
        names = []
        for row in range(GRID[1]):
            for col in range(GRID[0]):
                if (col, row) not in self.covered:
                    names.append(_part_name(col, row))
        return names


def _part_name(col: int, row: int) -> str:
    return f"{ROW_NAMES[row]} {COLUMN_NAMES[col]}"


@dataclass
class LensCalibration:
    size: tuple[int, int]
    """The views' (width, height) [px]: the lens is measured at this resolution."""
    K: np.ndarray
    dist: np.ndarray
    """k1, k2, p1, p2, k3."""
    rms_px: float
    view_errors_px: dict[str, float]
    """Each view used: the RMS distance of its corners from where the fitted lens puts them."""
    rejected: list[Rejection] = field(default_factory=list)
    coverage: Coverage = field(default_factory=lambda: Coverage(frozenset()))

    @property
    def views_used(self) -> int:
        return len(self.view_errors_px)

    def warnings(self) -> list[str]:
        out = []
        corners = self.coverage.uncovered_corners
        if corners:
            out.append(
                f"no view reached the frame's {', '.join(corners)} corner{'s' if len(corners) > 1 else ''}: "
                "the distortion there is extrapolated; add views with the board there"
            )
        if self.views_used < ENOUGH_VIEWS:
            out.append(
                f"only {self.views_used} views: {ENOUGH_VIEWS} or more, tilted every way, measure a lens well"
            )
        return out

    def camera_table(self) -> dict[str, float | int]:
        """The ``[camera]`` keys of a camera profile."""
        k1, k2, p1, p2, k3 = (float(v) for v in self.dist)
        return {
            "width_px": self.size[0],
            "height_px": self.size[1],
            "fx": float(self.K[0, 0]),
            "fy": float(self.K[1, 1]),
            "cx": float(self.K[0, 2]),
            "cy": float(self.K[1, 2]),
            "k1": k1,
            "k2": k2,
            "p1": p1,
            "p2": p2,
            "k3": k3,
        }

    def summary(self) -> dict[str, object]:
        """The figures ``--json`` prints."""
        return {
            "fx": float(self.K[0, 0]),
            "fy": float(self.K[1, 1]),
            "cx": float(self.K[0, 2]),
            "cy": float(self.K[1, 2]),
            "dist": [float(v) for v in self.dist],
            "rms_px": self.rms_px,
            "views_used": self.views_used,
            "views_rejected": [{"view": r.name, "reason": r.reason} for r in self.rejected],
            "view_errors_px": self.view_errors_px,
            "coverage": self.coverage.fraction,
            "warnings": self.warnings(),
        }


def calibrate(
    views: list[BoardView], size: tuple[int, int], rejected: list[Rejection] | None = None
) -> LensCalibration:
    """Fit the lens to ``views`` of ``size`` (width, height); views that do not fit the others
    are left out (and added to the rejections) and the lens fitted again without them."""
    rejected = list(rejected or [])
    calibration = _fit(views, size)
    errors = calibration.view_errors_px
    median = float(np.median(list(errors.values())))
    limit = max(OUTLIER_FACTOR * median, OUTLIER_FLOOR_PX)
    outliers = {v.name for v in views if errors[v.name] > limit}
    if outliers and len(views) - len(outliers) >= MIN_VIEWS:
        for view in (v for v in views if v.name in outliers):
            rejected.append(
                Rejection(
                    view.name,
                    f"reprojection error {errors[view.name]:.2f} px, over {OUTLIER_FACTOR:g} times the "
                    f"median {median:.2f} px: the board moved, was bent, or is another board",
                )
            )
        calibration = _fit([v for v in views if v.name not in outliers], size)
    calibration.rejected = rejected
    return calibration


def _fit(views: list[BoardView], size: tuple[int, int]) -> LensCalibration:
    if len(views) < MIN_VIEWS:
        raise CalibrationError(
            f"{len(views)} usable view{'s' if len(views) != 1 else ''} of the board: "
            f"a calibration needs at least {MIN_VIEWS} ({ENOUGH_VIEWS} or more to measure a lens well)"
        )
    names = [v.name for v in views]
    if len(set(names)) < len(names):
        raise CalibrationError("two views have the same name: each view is reported by its name")
    rms, K, dist, rvecs, tvecs = cv2.calibrateCamera(
        [v.object_points for v in views], [v.image_points for v in views], size, None, None
    )
    errors = {}
    for view, rvec, tvec in zip(views, rvecs, tvecs, strict=True):
        projected, _ = cv2.projectPoints(view.object_points, rvec, tvec, K, dist)
        residual = projected.reshape(-1, 2) - view.image_points
        errors[view.name] = float(np.sqrt((residual**2).sum(axis=1).mean()))
    return LensCalibration(
        size=size,
        K=K,
        dist=dist.ravel()[:5].astype(float),
        rms_px=float(rms),
        view_errors_px=errors,
        coverage=Coverage.of(views, size),
    )
