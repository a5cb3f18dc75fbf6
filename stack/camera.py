"""The camera's intrinsics as the config describes them (both backends)."""

from __future__ import annotations

import numpy as np

from stack.config.schema import CameraConfig


def intrinsics(config: CameraConfig) -> tuple[np.ndarray, np.ndarray]:
    """Camera matrix K and OpenCV distortion coefficients (k1, k2, p1, p2).

    The focal length is ``px_per_m * height_m`` (the table's scale at the
    centre times the camera's height) and the principal point the image
    centre, in OpenCV's convention of pixel centres at integer coordinates.
    """
    f = config.px_per_m * config.height_m
    K = np.array([[f, 0.0, (config.width_px - 1) / 2], [0.0, f, (config.height_px - 1) / 2], [0.0, 0.0, 1.0]])
    return K, np.array([config.k1, config.k2, 0.0, 0.0])
