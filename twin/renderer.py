"""The synthetic overhead camera: renders the table as the real camera sees it.

The static scene (floor, table, lighting falloff, obstacles, reference
markers) is drawn once. Robots are warped into place as pre-drawn patches on
a canvas that is kept from frame to frame: only robots that moved (or were
hidden or shown) are drawn again, over the static scene restored where they
were, together with any robot whose window touches that region (so the
canvas is what drawing every robot afresh would give, pixel for pixel). With
motion blur, which smears each robot into its surroundings, every frame is
drawn afresh. Each frame then copies the canvas and applies the optional
optics and sensor effects: defocus blur, lens distortion, sensor noise, and
the JPEG compression of a camera's MJPEG stream.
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
from twin.settings import twin_settings

_SHIFT = 4
"""Sub-pixel bits of OpenCV's polygon fill: coordinates in 1/16 px."""
_NOISE_PAD = 64
_SUPERSAMPLE = 8
_MARGIN_PX = 2
"""Pixels around a warped patch that its window includes."""

Window = tuple[int, int, int, int]
"""A pixel window (x0, y0, x1, y1), end exclusive."""


class SyntheticCamera:
    def __init__(
        self, config: ArenaConfig, robot_ids: list[int], rng: np.random.Generator | None = None
    ) -> None:
        self.config = config
        self.effects = twin_settings(config).effects
        self.model = CameraModel(config.camera)
        self.robot_ids = list(robot_ids)
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self._tops = [RobotTop(config, rid, config.camera.scale_px_per_m()) for rid in self.robot_ids]
        self.hidden: set[int] = set()
        """Robots out of the camera's sight (an occluded marker): not drawn."""
        self._falloff_scale = self._falloff_field()
        self.background = self._render_static()
        self._distortion = self.model.distortion_maps()
        self._blur_reach_px = _gaussian_radius(self.effects.blur_sigma_px)
        self._blurred, self._delivered = self._optics_of(self.background)
        self._optics_windows: list[Window] = []
        """The windows where the last frame's scene differed from the static one."""
        self._noise = self._noise_bank() if self.effects.noise_std > 0 else None
        self._canvas = self.background.copy()
        self._drawn: list[tuple[float, float, float] | None] = [None] * len(self.robot_ids)
        """The pose each robot is drawn at on the canvas (None: not drawn)."""
        self._windows: list[Window | None] = [None] * len(self.robot_ids)
        self._warps: list[np.ndarray] = [np.eye(3)] * len(self.robot_ids)
        """Where each robot is drawn: its window on the canvas and its patch -> image warp."""

    # ---------------------------------------------------------- static scene
    def _render_static(self) -> np.ndarray:
        """Floor, table, obstacles and reference markers, supersampled.

        Drawn at ``_SUPERSAMPLE`` times the resolution with the pixel-centre
        rule and area-averaged down, every edge pixel gets the grey of the
        fraction it covers. (OpenCV's LINE_AA fill grows shapes by about
        0.7 px, which perception would then measure.)
        """
        config, look = self.config, twin_settings(self.config).look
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
        wanted = [
            None if rid in self.hidden or rid in hide else (x, y, phi)
            for rid, (x, y, phi) in zip(self.robot_ids, np.asarray(poses, dtype=float).tolist(), strict=True)
        ]
        if self.effects.motion_blur and velocities is not None:
            scene = self.background.copy()
            windows = []
            for i, pose in enumerate(wanted):
                if pose is not None and (window := self._draw_smeared(scene, i, pose, velocities[i])):
                    windows.append(window)
        else:
            self._update_canvas(wanted)
            scene = self._canvas
            windows = [w for w in self._windows if w is not None]
        frame = self._optics(scene, windows)
        w, h = self.model.size
        if self._noise is not None:
            dy, dx = self.rng.integers(0, _NOISE_PAD, size=2)
            positive, negative = self._noise
            cv2.add(frame, positive[dy : dy + h, dx : dx + w], dst=frame)
            cv2.subtract(frame, negative[dy : dy + h, dx : dx + w], dst=frame)
        if self.config.camera.color:
            frame = cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR)
        if self.effects.jpeg_quality is not None:
            frame = _through_jpeg(frame, self.effects.jpeg_quality)
        return frame

    # ---------------------------------------------------------------- optics
    def _optics_of(self, scene: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The whole scene defocused, then bent through the lens."""
        blurred = scene.copy()
        if self.effects.blur_sigma_px > 0:
            cv2.GaussianBlur(blurred, (0, 0), self.effects.blur_sigma_px, dst=blurred)
        delivered = (
            blurred if self._distortion is None else cv2.remap(blurred, *self._distortion, cv2.INTER_LINEAR)
        )
        return blurred, delivered

    def _optics(self, scene: np.ndarray, windows: list[Window]) -> np.ndarray:
        """The delivered frame of ``scene``, which differs from the static scene only inside
        ``windows``: defocus and lens are applied again only where this frame or the last one
        differed from the static scene (a full frame's blur and remap cost more than all the
        drawing), with the same result, pixel for pixel, as applying them to the whole."""
        if self.effects.blur_sigma_px == 0 and self._distortion is None:
            return scene.copy()
        changed = [self._reblur(scene, window) for window in (*self._optics_windows, *windows)]
        if self._distortion is not None:
            for region in changed:
                self._redistort(region)
        self._optics_windows = list(windows)
        return self._delivered.copy()

    def _reblur(self, scene: np.ndarray, window: Window) -> Window:
        """Defocus again the pixels that ``window`` of the scene reaches; returns them."""
        if self.effects.blur_sigma_px == 0:
            self._blurred[window[1] : window[3], window[0] : window[2]] = scene[
                window[1] : window[3], window[0] : window[2]
            ]
            return window
        r = self._blur_reach_px
        x0, y0, x1, y1 = _grow(window, r, scene.shape)
        sx0, sy0, sx1, sy1 = _grow((x0, y0, x1, y1), r, scene.shape)  # what those pixels see
        block = cv2.GaussianBlur(scene[sy0:sy1, sx0:sx1], (0, 0), self.effects.blur_sigma_px)
        self._blurred[y0:y1, x0:x1] = block[y0 - sy0 : y1 - sy0, x0 - sx0 : x1 - sx0]
        return x0, y0, x1, y1

    def _redistort(self, region: Window) -> None:
        """Bend again the delivered pixels whose source reaches ``region`` (undistorted pixels)."""
        assert self._distortion is not None
        x0, y0, x1, y1 = _grow(region, 1, self._blurred.shape)  # a bilinear sample's reach
        steps = max(x1 - x0, y1 - y0) // 4 + 2
        xs, ys = np.linspace(x0, x1, steps), np.linspace(y0, y1, steps)
        edge = np.concatenate(
            [
                np.column_stack([xs, np.full(steps, y0)]),
                np.column_stack([xs, np.full(steps, y1)]),
                np.column_stack([np.full(steps, x0), ys]),
                np.column_stack([np.full(steps, x1), ys]),
            ]
        )
        bent = self.model.lens.distort(edge)
        h, w = self._delivered.shape[:2]
        dx0, dy0 = np.maximum(np.floor(bent.min(axis=0)).astype(int) - 2, 0)
        dx1, dy1 = np.minimum(np.ceil(bent.max(axis=0)).astype(int) + 3, (w, h))
        if dx1 <= dx0 or dy1 <= dy0:
            return
        map1, map2 = self._distortion
        self._delivered[dy0:dy1, dx0:dx1] = cv2.remap(
            self._blurred, map1[dy0:dy1, dx0:dx1], map2[dy0:dy1, dx0:dx1], cv2.INTER_LINEAR
        )

    def _update_canvas(self, wanted: list[tuple[float, float, float] | None]) -> None:
        """Draw again the robots whose pose or visibility changed, and every robot whose
        window touches the region that restores (in index order, as a fresh frame would)."""
        changed = [i for i, pose in enumerate(wanted) if pose != self._drawn[i]]
        if not changed:
            return
        region: list[Window] = [w for i in changed if (w := self._windows[i]) is not None]
        redraw = set(changed)
        for i in changed:
            pose = wanted[i]
            if pose is None:
                self._windows[i] = None
                continue
            self._warps[i] = self._patch_warp(i, pose)
            window = patch_window(self._canvas.shape, self._tops[i].image.shape, self._warps[i], _MARGIN_PX)
            self._windows[i] = window
            if window is not None:
                region.append(window)
        grown = True
        while grown:  # every robot drawn where the region restores is drawn again
            grown = False
            for i, window in enumerate(self._windows):
                if i not in redraw and window is not None and any(_overlap(window, r) for r in region):
                    redraw.add(i)
                    region.append(window)
                    grown = True
        for x0, y0, x1, y1 in region:
            self._canvas[y0:y1, x0:x1] = self.background[y0:y1, x0:x1]
        for i in sorted(redraw):
            window = self._windows[i]
            if window is not None:
                _warp_into(self._canvas, self._patch(i, wanted[i]), self._warps[i], window, cv2.INTER_LINEAR)
            self._drawn[i] = wanted[i]

    def _patch_warp(self, i: int, pose: tuple[float, float, float]) -> np.ndarray:
        """Robot i's patch pixels -> image pixels at ``pose``."""
        x, y, phi = pose
        c, s = math.cos(phi), math.sin(phi)
        return (
            self.model.homography
            @ np.array([[c, -s, x], [s, c, y], [0.0, 0.0, 1.0]])
            @ self._tops[i].patch_to_robot
        )

    def _patch(self, i: int, pose: tuple[float, float, float] | None) -> np.ndarray:
        """Robot i's patch, dimmed by the lighting where it stands."""
        patch = self._tops[i].image
        if self._falloff_scale is None or pose is None:
            return patch
        w, h = self.model.size
        u, v = self.model.world_to_undistorted(np.array(pose[:2])).round().astype(int)[0]
        scale = float(self._falloff_scale[min(max(v, 0), h - 1), min(max(u, 0), w - 1)])
        return cv2.convertScaleAbs(patch, alpha=scale)

    def _draw_smeared(
        self, image: np.ndarray, i: int, pose: tuple[float, float, float], velocity: np.ndarray
    ) -> Window | None:
        """Warp robot i's patch into ``image`` at ``pose``, smeared along ``velocity``; returns
        the window drawn (None: off the image)."""
        margin = _MARGIN_PX + self._blur_reach(velocity)
        warp = self._patch_warp(i, pose)
        window = patch_window(image.shape, self._tops[i].image.shape, warp, margin)
        if window is None:
            return None
        self._motion_blur(_warp_into(image, self._patch(i, pose), warp, window, cv2.INTER_LINEAR), velocity)
        return window

    def _blur_reach(self, velocity: np.ndarray) -> int:
        """Half the length of a robot's smear during the exposure [px]."""
        speed = math.hypot(velocity[0], velocity[1])
        return int(math.ceil(speed * self.effects.exposure_s * self.config.camera.scale_px_per_m() / 2))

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


def patch_window(
    shape: tuple[int, ...], patch_shape: tuple[int, ...], warp: np.ndarray, margin: int
) -> Window | None:
    """The window of an image of ``shape`` that a patch warped through ``warp`` (patch ->
    image) lands on, grown by ``margin``; None when it falls off the image."""
    h, w = shape[:2]
    high_y, high_x = patch_shape[0] - 0.5, patch_shape[1] - 0.5
    (a, b, c), (d, e, f), (g, k, m) = warp.tolist()  # plain floats: for four points, cheaper
    px, py = [], []
    for u, v in ((-0.5, -0.5), (high_x, -0.5), (high_x, high_y), (-0.5, high_y)):
        z = g * u + k * v + m
        px.append((a * u + b * v + c) / z)
        py.append((d * u + e * v + f) / z)
    x0 = max(math.floor(min(px)) - margin, 0)
    y0 = max(math.floor(min(py)) - margin, 0)
    x1 = min(math.ceil(max(px)) + margin + 1, w)
    y1 = min(math.ceil(max(py)) + margin + 1, h)
    if x1 <= x0 or y1 <= y0:
        return None
    return x0, y0, x1, y1


def warp_patch(
    image: np.ndarray, patch: np.ndarray, warp: np.ndarray, flags: int, margin: int = 1
) -> np.ndarray | None:
    """Warp ``patch`` into ``image`` in place through the 3 x 3 ``warp`` (patch -> image).

    Only the window the patch lands on is touched (pixels around it keep their
    values); returns that window, or None when the patch falls off the image.
    """
    window = patch_window(image.shape, patch.shape, warp, margin)
    return None if window is None else _warp_into(image, patch, warp, window, flags)


def _warp_into(
    image: np.ndarray, patch: np.ndarray, warp: np.ndarray, window: Window, flags: int
) -> np.ndarray:
    x0, y0, x1, y1 = window
    roi = image[y0:y1, x0:x1]
    to_roi = warp.copy()
    to_roi[0] -= x0 * warp[2]
    to_roi[1] -= y0 * warp[2]
    cv2.warpPerspective(
        patch, to_roi, (x1 - x0, y1 - y0), dst=roi, flags=flags, borderMode=cv2.BORDER_TRANSPARENT
    )
    return roi


def _gaussian_radius(sigma: float) -> int:
    """The reach of OpenCV's Gaussian blur of 8-bit images at ``sigma`` [px] (its kernel is
    round(6 sigma + 1), made odd, wide)."""
    if sigma <= 0:
        return 0
    return (int(round(sigma * 6 + 1)) | 1) // 2


def _grow(window: Window, by: int, shape: tuple[int, ...]) -> Window:
    x0, y0, x1, y1 = window
    h, w = shape[:2]
    return max(x0 - by, 0), max(y0 - by, 0), min(x1 + by, w), min(y1 + by, h)


def _through_jpeg(image: np.ndarray, quality: int) -> np.ndarray:
    """The image as a camera's MJPEG stream delivers it: JPEG-encoded and decoded again."""
    ok, encoded = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, quality])
    if not ok:
        raise ValueError("the frame could not be JPEG-encoded")
    decoded = cv2.imdecode(encoded, cv2.IMREAD_UNCHANGED)
    assert decoded is not None, "OpenCV decodes what it has just encoded"
    return decoded


def _overlap(a: Window, b: Window) -> bool:
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]
