"""Views of a ChArUco board held under the twin's camera, seen through its lens.

A lens is calibrated from photographs of a printed board held at many poses;
on the twin those photographs are rendered, so calibrating them and
comparing the result with the lens that drew them is a test of the whole
calibration (``arena calibrate camera``). Each view is ray-traced from the
image side: every pixel of the delivered (distorted) image is taken back
through the lens to a ray, the ray meets the board's plane, and the board's
printed image is sampled there. Pixels are supersampled and area-averaged, so
edges get the grey of the fraction they cover, as a sensor's do.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from stack.camera import Lens
from stack.config.schema import CameraConfig
from stack.perception.charuco import BoardSpec

SUPERSAMPLE = 2
"""Samples per pixel along each axis."""
TEXTURE_PX_PER_SAMPLE = 2.0
"""The board's image is drawn at about this many of its pixels per sample, so bilinear
sampling of it blurs nothing a sample could resolve."""
PAPER = 255
"""The white page around the printed board."""


@dataclass(frozen=True)
class BoardPose:
    """Board -> camera: ``rvec`` (Rodrigues) and ``tvec`` [m], OpenCV's convention (the board's
    x along its rows, y down its columns, z away from the printed side)."""

    rvec: tuple[float, float, float]
    tvec: tuple[float, float, float]


class BoardViewRenderer:
    """Renders views of one board through one camera's lens (the rays are traced once)."""

    def __init__(self, camera: CameraConfig, spec: BoardSpec, margin_squares: float = 0.75) -> None:
        self.size = (camera.width_px, camera.height_px)
        self.lens = Lens(camera)
        self.spec = spec
        self.margin_m = margin_squares * spec.square_m
        w, h = self.size
        k = SUPERSAMPLE
        # sample (i, j) of pixel (col, row) sits at col + (i + 0.5) / k - 0.5
        offsets = (np.arange(w * k) + 0.5) / k - 0.5, (np.arange(h * k) + 0.5) / k - 0.5
        cols, rows = np.meshgrid(*offsets)
        undistorted = self.lens.undistort(np.column_stack([cols.ravel(), rows.ravel()]))
        rays = np.linalg.solve(self.lens.K, np.column_stack([undistorted, np.ones(len(undistorted))]).T)
        self._rays = rays.astype(np.float32)
        """(3, H k * W k) camera rays of the samples (z = 1)."""

    def render(self, pose: BoardPose, background: int = 70, texture_scale: float | None = None) -> np.ndarray:
        """One grey view (H, W) uint8: the board on its white page over a ``background``."""
        w, h = self.size
        k = SUPERSAMPLE
        R, _ = cv2.Rodrigues(np.array(pose.rvec, dtype=float))
        t = np.array(pose.tvec, dtype=float)
        wanted = texture_scale or self._texture_scale(R, t)
        scale = self.spec.square_px(wanted) / self.spec.square_m
        texture = self._texture(scale)
        # A ray s * d meets the plane {R (x, y, 0) + t}: (x, y, s) = [r1 r2 -d]^-1 (-t), which is
        # the plane's homography inverted: (x, y, 1) ~ [r1 r2 t]^-1 d.
        to_board = np.linalg.inv(np.column_stack([R[:, 0], R[:, 1], t]))
        to_texture = np.array(
            [[scale, 0, self.margin_m * scale - 0.5], [0, scale, self.margin_m * scale - 0.5]]
        )
        full = np.vstack([to_texture, [0.0, 0.0, 1.0]]) @ to_board
        q = full.astype(np.float32) @ self._rays
        in_front = q[2] > 0
        np.divide(q[0], q[2], out=q[0])
        np.divide(q[1], q[2], out=q[1])
        q[0][~in_front] = -1e6
        map_x = q[0].reshape(h * k, w * k)
        map_y = q[1].reshape(h * k, w * k)
        big = cv2.remap(
            texture, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=background
        )
        return cv2.resize(big, (w, h), interpolation=cv2.INTER_AREA)

    def _texture_scale(self, R: np.ndarray, t: np.ndarray) -> float:
        """Texture pixels per board metre: about TEXTURE_PX_PER_SAMPLE per sample where the board
        is nearest the camera."""
        fx = float(self.lens.K[0, 0])
        width, height = self.spec.size_m
        corners = np.array([[0, 0, 0], [width, 0, 0], [width, height, 0], [0, height, 0]], dtype=float)
        nearest = float(min((corners @ R.T + t)[:, 2]))
        return TEXTURE_PX_PER_SAMPLE * SUPERSAMPLE * fx / max(nearest, 0.05)

    def _texture(self, scale: float) -> np.ndarray:
        board = self.spec.image(scale)
        pad = int(round(self.margin_m * scale))
        return cv2.copyMakeBorder(board, pad, pad, pad, pad, cv2.BORDER_CONSTANT, value=PAPER)


def board_poses(
    camera: CameraConfig, spec: BoardSpec, n: int, rng: np.random.Generator, *, max_tilt_deg: float = 50.0
) -> list[BoardPose]:
    """``n`` poses of a board held under the camera as a careful operator holds it: its
    centre spread over the frame (the frame's corners too), 0.45 to 0.9 m from the camera,
    tilted up to ``max_tilt_deg`` towards every side and turned in its plane."""
    lens = Lens(camera)
    w, h = camera.width_px, camera.height_px
    width, height = spec.size_m
    centre = np.array([width / 2, height / 2, 0.0])
    cells = [(i, j) for j in range(3) for i in range(3)]
    poses = []
    for k in range(n):
        i, j = cells[k % len(cells)]
        target = np.array([(i + rng.uniform(0.2, 0.8)) * w / 3, (j + rng.uniform(0.2, 0.8)) * h / 3])
        depth = rng.uniform(0.35, 0.7)
        ray = np.linalg.solve(lens.K, np.array([*lens.undistort(target)[0], 1.0]))
        axis_angle = rng.uniform(0, 2 * math.pi)
        tilt = math.radians(rng.uniform(10.0, max_tilt_deg))
        tilt_vec = tilt * np.array([math.cos(axis_angle), math.sin(axis_angle), 0.0])
        turn = np.array([0.0, 0.0, rng.uniform(-math.pi / 6, math.pi / 6)])
        R = cv2.Rodrigues(tilt_vec)[0] @ cv2.Rodrigues(turn)[0]
        t = depth * ray - R @ centre
        rvec = cv2.Rodrigues(R)[0].ravel()
        poses.append(BoardPose(tuple(map(float, rvec)), tuple(map(float, t))))  # type: ignore[arg-type]
    return poses
