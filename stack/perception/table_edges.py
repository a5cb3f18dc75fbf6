"""How well the table's calibration fits its own edges: a check of the camera's lens.

The reference markers sit near the table's corners, and a homography fits their corners
well through almost any lens. The table's edges run between them, where radial
distortion moves the image most; so the fitted table's edges are compared with where
the frame's grey steps from the dark floor to the light table. Through the right lens
they agree to a fraction of a millimetre; through a wrong one, by millimetres.
"""

from __future__ import annotations

import numpy as np

from stack.perception.calibration import TableCalibration
from stack.perception.edges import crossing_offsets

SPAN = (0.15, 0.85)
"""The stretch of each edge sampled, as fractions of its length (the markers are at the ends)."""


def edge_misfit_mm(
    gray: np.ndarray, calibration: TableCalibration, width_m: float, height_m: float, per_edge: int = 15
) -> np.ndarray:
    """The distance [mm] from where the calibration puts each sample of the table's edges to
    where the frame shows that edge; NaN where the frame shows no clean step there."""
    t = np.linspace(*SPAN, per_edge)
    zeros, ones = np.zeros_like(t), np.ones_like(t)
    # points on the edges [m] and the inward direction (towards the light table) at each
    points = np.concatenate(
        [
            np.column_stack([t * width_m, zeros]),
            np.column_stack([t * width_m, ones * height_m]),
            np.column_stack([zeros, t * height_m]),
            np.column_stack([ones * width_m, t * height_m]),
        ]
    )
    inward = np.concatenate(
        [np.tile(d, (per_edge, 1)) for d in ((0.0, 1.0), (0.0, -1.0), (1.0, 0.0), (-1.0, 0.0))]
    )
    pixels = calibration.to_pixels(points)
    normals = calibration.to_pixels(points + 0.001 * inward) - pixels
    px_per_mm = np.linalg.norm(normals, axis=1)
    normals /= px_per_mm[:, None]
    offsets, crossed, contrast = crossing_offsets(gray, pixels, normals)
    misfit = np.abs(offsets) / px_per_mm
    return np.where(crossed & contrast, misfit, np.nan)
