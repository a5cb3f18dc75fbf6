"""The synthetic overhead camera: renders the table as the real camera sees it.

The static scene (floor, table, lighting falloff, obstacles, reference
markers) is drawn once; each frame copies it and warps one pre-drawn patch per
robot into place, then applies the optional optics and sensor effects:
motion blur of moving robots, defocus blur, lens distortion, sensor noise.
Everything is drawn through :class:`CameraModel`, so the frames exercise the
same calibration and detection a real camera does.
"""

from __future__ import annotations

import math
from collections.abc import Collection

import cv2
import numpy as np

from stack.config.schema import ArenaConfig
from stack.geometry import obstacle_outline
from stack.markers import aruco_dictionary, reference_marker_corners
from twin.camera_model import CameraModel
from twin.markers import RobotTop, marker_image

_SHIFT = 4
"""Sub-pixel bits of OpenCV's polygon fill: coordinates in 1/16 px."""
_NOISE_PAD = 64
_SUPERSAMPLE = 8


class SyntheticCamera:
    def __init__(
        self, config: ArenaConfig, robot_ids: list[int], rng: np.random.Generator | None = None
    ) -> None:
        self.config = config
        self.effects = config.effects
        self.model = CameraModel(config.camera)
        self.robot_ids = list(robot_ids)
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self._tops = [RobotTop(config, rid, config.camera.px_per_m) for rid in self.robot_ids]
        self.hidden: set[int] = set()
        """Robots out of the camera's sight (an occluded marker): not drawn."""
        self._falloff_scale = self._falloff_field()
        self.background = self._render_static()
        self._distortion = self.model.distortion_maps()
        self._noise = self._noise_bank() if self.effects.noise_std > 0 else None

    # ---------------------------------------------------------- static scene
    def _render_static(self) -> np.ndarray:
        """Floor, table, obstacles and reference markers, supersampled.

        Drawn at ``_SUPERSAMPLE`` times the resolution with the pixel-centre
        rule and area-averaged down, every edge pixel gets the grey of the
        fraction it covers. (OpenCV's LINE_AA fill grows shapes by about
        0.7 px, which perception would then measure.)
        """
        config, look = self.config, self.config.look
        w, h = self.model.size
        k = _SUPERSAMPLE
        big = np.full((h * k, w * k), look.floor, np.uint8)

        # full-resolution pixel p spans supersampled pixels k p .. k p + k - 1
        def big_pixels(points_m: np.ndarray) -> np.ndarray:
            p = self.model.world_to_undistorted(points_m)
            return p * k + (k - 1) / 2

        def fill(outline_m: np.ndarray, level: int) -> None:
            fixed = np.round(big_pixels(outline_m) * (1 << _SHIFT)).astype(np.int32)
            cv2.fillPoly(big, [fixed], int(level), lineType=cv2.LINE_8, shift=_SHIFT)

        width, height = config.table.width_m, config.table.height_m
        fill(np.array([[0, 0], [width, 0], [width, height], [0, height]]), look.table)
        for obstacle in config.scenario.obstacles:
            fill(obstacle_outline(obstacle), look.obstacle)
        dictionary = aruco_dictionary(config.markers.dictionary)
        cell_px = 8
        for marker_id, corners in reference_marker_corners(config).items():
            marker = marker_image(dictionary, marker_id, cell_px)
            side = marker.shape[0]
            src = np.array(
                [[-0.5, -0.5], [side - 0.5, -0.5], [side - 0.5, side - 0.5], [-0.5, side - 0.5]], np.float32
            )
            dst = big_pixels(corners).astype(np.float32)
            warp_patch(big, marker, cv2.getPerspectiveTransform(src, dst), cv2.INTER_NEAREST)
        image = cv2.resize(big, (w, h), interpolation=cv2.INTER_AREA)
        if self._falloff_scale is not None:
            image = np.round(image * self._falloff_scale).astype(np.uint8)
        return image

    def _falloff_field(self) -> np.ndarray | None:
        """Brightness factor per pixel: 1 at the centre, 1 - falloff at the corners."""
        falloff = self.effects.lighting_falloff
        if falloff == 0:
            return None
        w, h = self.model.size
        cols, rows = np.meshgrid(np.linspace(-1, 1, w), np.linspace(-1, 1, h))
        return 1.0 - falloff * (cols**2 + rows**2) / 2.0

    def _noise_bank(self) -> tuple[np.ndarray, np.ndarray]:
        """Positive and negative parts of a Gaussian field larger than a frame.

        A frame takes a random window of it: drawing 1280 x 720 normals per
        frame would cost more than all the rest of the rendering.
        """
        w, h = self.model.size
        field = self.rng.normal(0.0, self.effects.noise_std, (h + _NOISE_PAD, w + _NOISE_PAD))
        field = np.clip(np.round(field), -255, 255)
        return np.maximum(field, 0).astype(np.uint8), np.maximum(-field, 0).astype(np.uint8)

    # ------------------------------------------------------------ per frame
    def render(
        self, poses: np.ndarray, velocities: np.ndarray | None = None, hide: Collection[int] = ()
    ) -> np.ndarray:
        """Draw a frame for robot poses (N, 3) [m, m, rad]; velocities (N, 3) drive motion blur.
        Robots in ``hide`` or :attr:`hidden` are not drawn (an occluded marker).

        Returns a new uint8 array, grey (H, W) or BGR (H, W, 3) as configured.
        """
        frame = self.background.copy()
        H = self.model.homography
        w, h = self.model.size
        blur = self.effects.motion_blur and velocities is not None
        speeds = velocities if velocities is not None else np.zeros_like(poses)
        for i, top in enumerate(self._tops):
            if self.robot_ids[i] in self.hidden or self.robot_ids[i] in hide:
                continue
            x, y, phi = poses[i]
            c, s = math.cos(phi), math.sin(phi)
            pose = np.array([[c, -s, x], [s, c, y], [0.0, 0.0, 1.0]])
            warp = H @ pose @ top.patch_to_robot
            patch = top.image
            if self._falloff_scale is not None:
                u, v = self.model.world_to_undistorted(poses[i, :2]).round().astype(int)[0]
                scale = float(self._falloff_scale[min(max(v, 0), h - 1), min(max(u, 0), w - 1)])
                patch = cv2.convertScaleAbs(patch, alpha=scale)
            margin = 2 + (self._blur_reach(speeds[i]) if blur else 0)
            roi = warp_patch(frame, patch, warp, cv2.INTER_LINEAR, margin)
            if roi is None:
                continue
            if blur:
                self._motion_blur(roi, speeds[i])
        if self.effects.blur_sigma_px > 0:
            cv2.GaussianBlur(frame, (0, 0), self.effects.blur_sigma_px, dst=frame)
        if self._distortion is not None:
            frame = cv2.remap(frame, *self._distortion, cv2.INTER_LINEAR)
        if self._noise is not None:
            dy, dx = self.rng.integers(0, _NOISE_PAD, size=2)
            positive, negative = self._noise
            cv2.add(frame, positive[dy : dy + h, dx : dx + w], dst=frame)
            cv2.subtract(frame, negative[dy : dy + h, dx : dx + w], dst=frame)
        if self.config.camera.color:
            return cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR)
        return frame

    def _blur_reach(self, velocity: np.ndarray) -> int:
        """Half the length of a robot's smear during the exposure [px]."""
        speed = math.hypot(velocity[0], velocity[1])
        return int(math.ceil(speed * self.effects.exposure_s * self.config.camera.px_per_m / 2))

    def _motion_blur(self, roi: np.ndarray, velocity: np.ndarray) -> None:
        """Average the robot's image along its image-plane velocity over the exposure.

        Rotation during the exposure is not smeared: at the robots' turn rates it
        moves the marker corners by well under a pixel.
        """
        reach = self._blur_reach(velocity)
        if reach < 1:
            return
        direction_px = self.model.homography[:2, :2] @ np.array([velocity[0], velocity[1]])
        norm = math.hypot(*direction_px)
        if norm == 0:
            return
        ux, uy = direction_px / norm
        size = 2 * reach + 1
        kernel = np.zeros((size, size), np.float32)
        for t in np.linspace(-reach, reach, 2 * size):
            kernel[int(round(reach + t * uy)), int(round(reach + t * ux))] += 1.0
        kernel /= kernel.sum()
        cv2.filter2D(roi, -1, kernel, dst=roi, borderType=cv2.BORDER_REPLICATE)


def warp_patch(
    image: np.ndarray, patch: np.ndarray, warp: np.ndarray, flags: int, margin: int = 1
) -> np.ndarray | None:
    """Warp ``patch`` into ``image`` in place through the 3 x 3 ``warp`` (patch -> image).

    Only the window the patch lands on is touched (pixels around it keep their
    values); returns that window, or None when the patch falls off the image.
    """
    h, w = image.shape[:2]
    side_y, side_x = patch.shape[:2]
    corners = np.array(
        [[-0.5, -0.5], [side_x - 0.5, -0.5], [side_x - 0.5, side_y - 0.5], [-0.5, side_y - 0.5]]
    )
    q = corners @ warp[:2, :2].T + warp[:2, 2]
    q /= (corners @ warp[2, :2] + warp[2, 2])[:, None]
    x0 = max(int(math.floor(q[:, 0].min())) - margin, 0)
    y0 = max(int(math.floor(q[:, 1].min())) - margin, 0)
    x1 = min(int(math.ceil(q[:, 0].max())) + margin + 1, w)
    y1 = min(int(math.ceil(q[:, 1].max())) + margin + 1, h)
    if x1 <= x0 or y1 <= y0:
        return None
    roi = image[y0:y1, x0:x1]
    to_roi = np.array([[1.0, 0.0, -x0], [0.0, 1.0, -y0], [0.0, 0.0, 1.0]]) @ warp
    cv2.warpPerspective(
        patch, to_roi, (x1 - x0, y1 - y0), dst=roi, flags=flags, borderMode=cv2.BORDER_TRANSPARENT
    )
    return roi
