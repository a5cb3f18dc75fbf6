"""Marker corners from lines fitted to the marker's four outer edges.

The ArUco detector's corners rest on a few pixels each: about 0.3 px of
error, a degree of heading on a 32 px marker. Every marker's outer border is
a straight dark-to-light step, so each edge is sampled across at many points
along it; each profile's step position (found by area, see
:func:`crossing_offsets`) gives a sub-pixel edge point; a line fitted through those
points is far steadier than any corner, and the corners are where adjacent
lines meet. All markers of a frame are done at once, vectorised.
"""

from __future__ import annotations

import cv2
import numpy as np

ALONG = np.linspace(0.15, 0.85, 16)
"""Where along each edge the profiles are taken (fractions of its length),
clear of the corners where the neighbouring edge would disturb them."""
ACROSS_PX = np.linspace(-2.5, 2.5, 11)
"""Sample offsets of a profile across the edge, outward positive [px]."""
METHOD = "area"
_NEXT = np.array([1, 2, 3, 0])
_PREVIOUS = np.array([3, 0, 1, 2])


def refine_corners(gray: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """Refine (M, 4, 2) marker corners, ordered clockwise in the image as ArUco gives them.

    Returns an array of the same shape. A marker whose edges cannot be fitted
    (too close to the image border, no contrast) keeps its input corners.
    """
    corners = np.asarray(corners, dtype=np.float64).reshape(-1, 4, 2)
    m = len(corners)
    if m == 0:
        return corners.copy()
    start = corners
    end = corners[:, _NEXT]
    direction = end - start  # (M, 4, 2)
    length = np.linalg.norm(direction, axis=2, keepdims=True)
    direction = direction / np.maximum(length, 1e-9)
    # Clockwise in image coordinates (y down): the outward normal of an edge is
    # its direction turned by -90 degrees.
    normal = np.stack([direction[..., 1], -direction[..., 0]], axis=-1)

    base = start[:, :, None, :] + ALONG[None, None, :, None] * (end - start)[:, :, None, :]  # (M,4,A,2)
    samples = base[..., None, :] + ACROSS_PX[None, None, None, :, None] * normal[:, :, None, None, :]
    h, w = gray.shape[:2]
    inside = (
        (samples[..., 0] >= 0)
        & (samples[..., 0] <= w - 1)
        & (samples[..., 1] >= 0)
        & (samples[..., 1] <= h - 1)
    ).all(axis=(1, 2, 3))

    offset, valid, contrast_ok = crossing_offsets(gray, samples, per_group_levels=True)
    points = base + offset[..., None] * normal[:, :, None, :]

    lines = _fit_lines(points, valid)  # (M, 4, 3) as a x + b y = c
    refined = _intersect(lines, lines[:, _PREVIOUS])  # corner k = edge k-1 meets edge k
    good = inside & contrast_ok.all(axis=1) & (valid.sum(axis=2) >= len(ALONG) // 2).all(axis=1)
    good &= np.isfinite(refined).all(axis=(1, 2))
    good &= (np.abs(refined - corners) < 3.0).all(axis=(1, 2))
    return np.where(good[:, None, None], refined, corners)


def crossing_offsets(
    gray: np.ndarray, samples: np.ndarray, per_group_levels: bool, min_contrast: float = 20.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Where grey profiles step from dark to light, to a small fraction of a pixel.

    ``samples`` is (..., P, S, 2): P profiles of S points each, taken at the
    offsets :data:`ACROSS_PX`, dark side first. The dark and light levels are
    the medians of the profiles' two first and two last samples, over each
    group of P profiles (``per_group_levels``) or per profile.

    The step's position is found by area, not by where the profile crosses its
    mid level: a profile that steps from dark to light at offset e holds
    (last offset - e) of normalised light, whatever the blur, and the
    trapezoid rule over bilinear samples of an area-sampled image keeps that
    exactly. The mid-level crossing instead locks towards pixel centres by up
    to 0.08 px, which on a marker edge a little off the pixel grid tilts the
    fitted line by up to half a degree.

    Returns the offsets (..., P) [px], whether each profile rises through its
    mid level, and whether each group (or profile) has contrast.
    """
    shape = samples.shape[:-1]
    profiles = sample_bilinear(gray, samples.reshape(-1, 2)).reshape(shape)
    level_axes = (-2, -1) if per_group_levels else (-1,)
    dark = np.median(profiles[..., :2], axis=level_axes, keepdims=True)
    light = np.median(profiles[..., -2:], axis=level_axes, keepdims=True)
    contrast = (light - dark)[..., 0]
    if per_group_levels:
        contrast = contrast[..., 0]
    above = profiles >= 0.5 * (dark + light)
    crossed = above.any(axis=-1) & (np.argmax(above, axis=-1) > 0)
    normalised = (profiles - dark) / np.maximum(light - dark, 1e-9)
    offsets = ACROSS_PX[-1] - np.trapezoid(normalised, ACROSS_PX, axis=-1)
    return offsets, crossed, contrast > min_contrast


def sample_bilinear(gray: np.ndarray, points: np.ndarray, row: int = 4096) -> np.ndarray:
    """Grey values at (N, 2) sub-pixel points (x, y), bilinear, as float64.

    remap() limits its output to 32767 columns, so the points go in rows.
    """
    n = len(points)
    rows = max(1, -(-n // row))
    padded = np.zeros((rows * row, 2), np.float32)
    padded[:n] = points
    grid = padded.reshape(rows, row, 2)
    values = cv2.remap(gray, grid[..., 0], grid[..., 1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    return values.reshape(-1)[:n].astype(np.float64)


def _fit_lines(points: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Total-least-squares lines through (M, 4, A, 2) points; returns (M, 4, 3) of (a, b, c)."""
    weight = valid.astype(np.float64)
    count = np.maximum(weight.sum(axis=2), 1.0)
    centre = (points * weight[..., None]).sum(axis=2) / count[..., None]
    d = (points - centre[:, :, None, :]) * weight[..., None]
    sxx = (d[..., 0] ** 2).sum(axis=2)
    syy = (d[..., 1] ** 2).sum(axis=2)
    sxy = (d[..., 0] * d[..., 1]).sum(axis=2)
    angle = 0.5 * np.arctan2(2 * sxy, sxx - syy)  # direction of largest spread
    a, b = -np.sin(angle), np.cos(angle)  # the line's normal
    c = a * centre[..., 0] + b * centre[..., 1]
    return np.stack([a, b, c], axis=-1)


def _intersect(first: np.ndarray, second: np.ndarray) -> np.ndarray:
    det = first[..., 0] * second[..., 1] - first[..., 1] * second[..., 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        x = (first[..., 2] * second[..., 1] - first[..., 1] * second[..., 2]) / det
        y = (first[..., 0] * second[..., 2] - first[..., 2] * second[..., 0]) / det
    return np.stack([x, y], axis=-1)
