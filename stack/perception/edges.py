"""Marker corners from lines fitted to the marker's four outer edges, compiled.

The ArUco detector's corners rest on a few pixels each: about 0.3 px of
error, a degree of heading on a 32 px marker. Every marker's outer border is
a straight dark-to-light step, so each edge is sampled across at many points
along it; each profile's step position (found by area, see
:func:`crossing_offsets`) gives a sub-pixel edge point; a line fitted through those
points is far steadier than any corner, and the corners are where adjacent
lines meet.

The kernels here (:mod:`stack.compiled`) also read a marker's 7 x 7 cells
and, for the tracker, follow a known marker from where it was predicted:
refine twice, then check that the cells still read as its id. Grey values
are sampled bilinearly in double precision (OpenCV's remap rounds sample
positions to 1/32 px).
"""

from __future__ import annotations

import math

import numpy as np

from stack.compiled import entry, inner
from stack.markers import ARUCO_CELLS as CELLS

ALONG = np.linspace(0.15, 0.85, 16)
"""Where along each edge the profiles are taken (fractions of its length),
clear of the corners where the neighbouring edge would disturb them."""
ACROSS_PX = np.linspace(-2.5, 2.5, 11)
"""Sample offsets of a profile across the edge, outward positive [px]."""
EDGE_MIN_CONTRAST = 20.0
"""Grey levels between an edge's dark and light sides for it to be fitted."""
MAX_SHIFT_PX = 3.0
"""A refined corner further than this from where the search started is not trusted."""
MAX_PASSES = 4
SETTLED_PX = 0.05
"""Refinement stops when no corner moves further than this in a pass (or after
:data:`MAX_PASSES` passes)."""
SUB = np.array([0.3, 0.7])
"""Sample points inside each cell (2 x 2), as fractions of the cell."""
RING = np.linspace(0.1, 0.9, 8)
"""Where along each side the light surround is sampled, half a cell outside the marker."""
DECODE_MIN_CONTRAST = 25.0
"""Grey levels between a marker's dark border and its light surround for its cells to be read."""
SIDE_RATIO = 0.15
"""A tracked marker whose sides change by more than this fraction in a frame is lost."""


def refine_corners(gray: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """Refine (M, 4, 2) marker corners, ordered clockwise in the image as ArUco gives them.

    Returns an array of the same shape. A marker whose edges cannot be fitted
    (too close to the image border, no contrast) keeps its input corners.
    """
    start = np.ascontiguousarray(corners, dtype=np.float64).reshape(-1, 4, 2)
    refined, _ = refine_quads(np.ascontiguousarray(gray), start, ALONG, ACROSS_PX)
    return refined


def crossing_offsets(
    gray: np.ndarray, points: np.ndarray, normals: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Where the grey profiles across (N, 2) points along their (N, 2) unit normals step
    from dark (inside) to light, to a small fraction of a pixel, each with its own levels.

    Returns the offsets (N,) along the normals [px], whether each profile rises
    through its mid level, and whether it has contrast.
    """
    return profile_steps(
        np.ascontiguousarray(gray),
        np.ascontiguousarray(points, dtype=np.float64),
        np.ascontiguousarray(normals, dtype=np.float64),
        ACROSS_PX,
        EDGE_MIN_CONTRAST,
    )


# ------------------------------------------------------------------ kernels
@inner
def _bilinear(gray, x, y):  # noqa: ANN001, ANN202
    """The grey value at (x, y), bilinear, the border replicated."""
    h, w = gray.shape
    fx0 = math.floor(x)
    fy0 = math.floor(y)
    fx = x - fx0
    fy = y - fy0
    x0 = min(max(int(fx0), 0), w - 1)
    x1 = min(max(int(fx0) + 1, 0), w - 1)
    y0 = min(max(int(fy0), 0), h - 1)
    y1 = min(max(int(fy0) + 1, 0), h - 1)
    top = gray[y0, x0] * (1.0 - fx) + gray[y0, x1] * fx
    bottom = gray[y1, x0] * (1.0 - fx) + gray[y1, x1] * fx
    return top * (1.0 - fy) + bottom * fy


@inner
def _bilinear_inside(gray, x, y):  # noqa: ANN001, ANN202
    """The grey value at (x, y) inside [0, w - 1] x [0, h - 1], bilinear."""
    h, w = gray.shape
    x0 = int(x)
    y0 = int(y)
    fx = x - x0
    fy = y - y0
    x1 = min(x0 + 1, w - 1)
    y1 = min(y0 + 1, h - 1)
    top = gray[y0, x0] * (1.0 - fx) + gray[y0, x1] * fx
    bottom = gray[y1, x0] * (1.0 - fx) + gray[y1, x1] * fx
    return top * (1.0 - fy) + bottom * fy


@inner
def _inside(x, y, w, h):  # noqa: ANN001, ANN202
    return 0.0 <= x <= w - 1 and 0.0 <= y <= h - 1


@inner
def _steps(profiles, dark, light, across, offsets, crossed):  # noqa: ANN001, ANN202
    """Step position by area and mid-level crossing of (P, S) profiles between levels
    ``dark`` and ``light``.

    The step's position is found by area, not by where the profile crosses its
    mid level: a profile that steps from dark to light at offset e holds
    (last offset - e) of normalised light, whatever the blur, and the
    trapezoid rule over bilinear samples of an area-sampled image keeps that
    exactly. The mid-level crossing instead locks towards pixel centres by up
    to 0.08 px, which on a marker edge a little off the pixel grid tilts the
    fitted line by up to half a degree.
    """
    n, s = profiles.shape
    mid = 0.5 * (dark + light)
    span = max(light - dark, 1e-9)
    for p in range(n):
        first = -1
        area = 0.0
        previous = (profiles[p, 0] - dark) / span
        if profiles[p, 0] >= mid:
            first = 0
        for j in range(1, s):
            value = (profiles[p, j] - dark) / span
            area += 0.5 * (previous + value) * (across[j] - across[j - 1])
            previous = value
            if first < 0 and profiles[p, j] >= mid:
                first = j
        offsets[p] = across[s - 1] - area
        crossed[p] = first > 0


@entry("Tuple((f8[::1], b1[::1], b1[::1]))(u1[:, ::1], f8[:, ::1], f8[:, ::1], f8[::1], f8)")
def profile_steps(gray, points, normals, across, min_contrast):  # noqa: ANN001, ANN201
    """Step positions of profiles across (N, 2) points along their normals, levels per
    profile (the mean of its two first and two last samples)."""
    n = points.shape[0]
    s = across.shape[0]
    offsets = np.zeros(n)
    crossed = np.zeros(n, np.bool_)
    contrast = np.zeros(n, np.bool_)
    profile = np.empty((1, s))
    for p in range(n):
        for j in range(s):
            profile[0, j] = _bilinear(
                gray, points[p, 0] + across[j] * normals[p, 0], points[p, 1] + across[j] * normals[p, 1]
            )
        dark = 0.5 * (profile[0, 0] + profile[0, 1])
        light = 0.5 * (profile[0, s - 2] + profile[0, s - 1])
        _steps(profile, dark, light, across, offsets[p : p + 1], crossed[p : p + 1])
        contrast[p] = light - dark > min_contrast
    return offsets, crossed, contrast


@inner
def _refine_quad(gray, quad, along, across, out):  # noqa: ANN001, ANN202
    """Fit a line to each outer edge of one (4, 2) quad and write where adjacent lines meet
    into ``out``; whether every edge could be fitted (``out`` is left alone otherwise)."""
    h, w = gray.shape
    a_n = along.shape[0]
    s = across.shape[0]
    lines = np.empty((4, 3))
    profiles = np.empty((a_n, s))
    ends = np.empty(2 * a_n)
    offsets = np.empty(a_n)
    crossed = np.empty(a_n, np.bool_)
    for e in range(4):
        x0, y0 = quad[e, 0], quad[e, 1]
        dx, dy = quad[(e + 1) % 4, 0] - x0, quad[(e + 1) % 4, 1] - y0
        length = max(math.hypot(dx, dy), 1e-9)
        # Clockwise in image coordinates (y down): the outward normal of an edge is
        # its direction turned by -90 degrees.
        nx, ny = dy / length, -dx / length
        # The samples fill a parallelogram: inside the image when its corners are.
        for i in (0, a_n - 1):
            for j in (0, s - 1):
                x, y = x0 + along[i] * dx + across[j] * nx, y0 + along[i] * dy + across[j] * ny
                if not _inside(x, y, w, h):
                    return False
        for i in range(a_n):
            bx, by = x0 + along[i] * dx, y0 + along[i] * dy
            for j in range(s):
                profiles[i, j] = _bilinear_inside(gray, bx + across[j] * nx, by + across[j] * ny)
            ends[2 * i] = profiles[i, 0]
            ends[2 * i + 1] = profiles[i, 1]
        dark = np.median(ends)
        for i in range(a_n):
            ends[2 * i] = profiles[i, s - 2]
            ends[2 * i + 1] = profiles[i, s - 1]
        light = np.median(ends)
        if light - dark <= EDGE_MIN_CONTRAST:
            return False
        _steps(profiles, dark, light, across, offsets, crossed)
        # Total least squares through the edge points of the profiles that crossed.
        count = 0
        cx = cy = 0.0
        for i in range(a_n):
            if crossed[i]:
                count += 1
                cx += x0 + along[i] * dx + offsets[i] * nx
                cy += y0 + along[i] * dy + offsets[i] * ny
        if count < a_n // 2:
            return False
        cx /= count
        cy /= count
        sxx = syy = sxy = 0.0
        for i in range(a_n):
            if crossed[i]:
                px = x0 + along[i] * dx + offsets[i] * nx - cx
                py = y0 + along[i] * dy + offsets[i] * ny - cy
                sxx += px * px
                syy += py * py
                sxy += px * py
        angle = 0.5 * math.atan2(2.0 * sxy, sxx - syy)  # direction of largest spread
        a, b = -math.sin(angle), math.cos(angle)  # the line's normal
        lines[e, 0], lines[e, 1], lines[e, 2] = a, b, a * cx + b * cy
    corners = np.empty((4, 2))
    for k in range(4):  # corner k: edge k-1 meets edge k
        a1, b1, c1 = lines[k, 0], lines[k, 1], lines[k, 2]
        a2, b2, c2 = lines[(k + 3) % 4, 0], lines[(k + 3) % 4, 1], lines[(k + 3) % 4, 2]
        det = a1 * b2 - b1 * a2
        if det == 0.0:
            return False
        x = (c1 * b2 - b1 * c2) / det
        y = (a1 * c2 - c1 * a2) / det
        if not (abs(x - quad[k, 0]) < MAX_SHIFT_PX and abs(y - quad[k, 1]) < MAX_SHIFT_PX):
            return False
        corners[k, 0], corners[k, 1] = x, y
    out[:, :] = corners
    return True


@inner
def _refine_converged(gray, quad, along, across, scratch, out):  # noqa: ANN001, ANN202
    """Refine a quad into ``out``, again from there until the corners settle.

    One fit from corners a pixel or two off samples the edges off-centre (the
    step near a profile's end biases its levels) and lands a few tenths of a
    pixel from where a fit from the true corners would; each further fit starts
    closer, and the result no longer depends on where the search began. Whether
    the first fit succeeded and the corners stayed within :data:`MAX_SHIFT_PX`
    of ``quad``.
    """
    if not _refine_quad(gray, quad, along, across, out):
        return False
    shift = np.abs(out - quad).max()  # a start already in place (a good prediction) settles at once
    for _ in range(MAX_PASSES - 1):
        if shift < SETTLED_PX or not _refine_quad(gray, out, along, across, scratch):
            break
        shift = np.abs(scratch - out).max()
        out[:, :] = scratch
    return bool(np.abs(out - quad).max() < MAX_SHIFT_PX)


@entry("Tuple((f8[:, :, ::1], b1[::1]))(u1[:, ::1], f8[:, :, ::1], f8[::1], f8[::1])")
def refine_quads(gray, quads, along, across):  # noqa: ANN001, ANN201
    """Every quad of (M, 4, 2) refined (see :func:`_refine_converged`), and which ones were."""
    out = quads.copy()
    good = np.zeros(quads.shape[0], np.bool_)
    first = np.empty((4, 2))
    for k in range(quads.shape[0]):
        good[k] = _refine_converged(gray, quads[k], along, across, first, out[k])
    return out, good


@inner
def _quad_point(quad, u, v):  # noqa: ANN001, ANN202
    """The point at unit-square coordinates (u right, v down) of a quad, bilinearly."""
    x = (
        (1 - u) * (1 - v) * quad[0, 0]
        + u * (1 - v) * quad[1, 0]
        + u * v * quad[2, 0]
        + (1 - u) * v * quad[3, 0]
    )
    y = (
        (1 - u) * (1 - v) * quad[0, 1]
        + u * (1 - v) * quad[1, 1]
        + u * v * quad[2, 1]
        + (1 - u) * v * quad[3, 1]
    )
    return x, y


@inner
def _read_one(gray, quad, cells, ring):  # noqa: ANN001, ANN202
    """Mean grey of each of a quad's 7 x 7 cells (row = v, column = u) into ``cells``, the
    light surround half a cell outside its sides into ``ring`` (32 points)."""
    for r in range(CELLS):
        for c in range(CELLS):
            total = 0.0
            for a in range(2):
                for b in range(2):
                    x, y = _quad_point(quad, (c + SUB[b]) / CELLS, (r + SUB[a]) / CELLS)
                    total += _bilinear(gray, x, y)
            cells[r, c] = 0.25 * total
    out = -0.5 / CELLS
    for i in range(8):
        t = RING[i]
        x, y = _quad_point(quad, t, out)
        ring[i] = _bilinear(gray, x, y)
        x, y = _quad_point(quad, 1 - out, t)
        ring[8 + i] = _bilinear(gray, x, y)
        x, y = _quad_point(quad, t, 1 - out)
        ring[16 + i] = _bilinear(gray, x, y)
        x, y = _quad_point(quad, out, t)
        ring[24 + i] = _bilinear(gray, x, y)


@inner
def _read_bits(gray, quad, cells, ring, bits):  # noqa: ANN001, ANN202
    """A quad's 5 x 5 data bits (1 = light) into ``bits``, read through its corners
    (``cells`` and ``ring`` are scratch); whether it reads as a marker at all: an all-dark
    border inside a light surround, with contrast between them."""
    _read_one(gray, quad, cells, ring)
    border = np.empty(4 * (CELLS - 1))
    n = 0
    for i in range(CELLS):
        border[n] = cells[0, i]
        border[n + 1] = cells[CELLS - 1, i]
        n += 2
    for i in range(1, CELLS - 1):
        border[n] = cells[i, 0]
        border[n + 1] = cells[i, CELLS - 1]
        n += 2
    dark = np.median(border)
    light = np.median(ring)
    level = 0.5 * (dark + light)
    if light - dark < DECODE_MIN_CONTRAST or border.max() >= level:
        return False
    for r in range(CELLS - 2):
        for c in range(CELLS - 2):
            bits[r, c] = 1 if cells[r + 1, c + 1] >= level else 0
    return True


@entry("Tuple((u1[:, :, ::1], b1[::1]))(u1[:, ::1], f8[:, :, ::1])")
def read_bits(gray, quads):  # noqa: ANN001, ANN201
    """The data bits (M, 5, 5) of (M, 4, 2) quads, and which quads read as markers."""
    m = quads.shape[0]
    bits = np.zeros((m, CELLS - 2, CELLS - 2), np.uint8)
    readable = np.zeros(m, np.bool_)
    cells = np.empty((CELLS, CELLS))
    ring = np.empty(32)
    for k in range(m):
        readable[k] = _read_bits(gray, quads[k], cells, ring, bits[k])
    return bits, readable


@inner
def _sides_agree(quad, reference):  # noqa: ANN001, ANN202
    for k in range(4):
        j = (k + 1) % 4
        side = math.hypot(quad[j, 0] - quad[k, 0], quad[j, 1] - quad[k, 1])
        expected = math.hypot(reference[j, 0] - reference[k, 0], reference[j, 1] - reference[k, 1])
        if abs(side - expected) > SIDE_RATIO * expected:
            return False
    return True


@entry("Tuple((f8[:, :, ::1], b1[::1]))(u1[:, ::1], f8[:, :, ::1], u1[:, :, ::1], f8[::1], f8[::1])")
def track_quads(gray, predicted, bits, along, across):  # noqa: ANN001, ANN201
    """Follow known markers from their predicted (M, 4, 2) corners (ArUco order).

    Each is refined from the prediction (:func:`_refine_converged`) and kept when
    its sides agree with the prediction's and its cells still read as its
    (M, 5, 5) ``bits``; returns the corners and which were kept.
    """
    m = predicted.shape[0]
    out = predicted.copy()
    kept = np.zeros(m, np.bool_)
    first = np.empty((4, 2))
    second = np.empty((4, 2))
    cells = np.empty((CELLS, CELLS))
    ring = np.empty(32)
    read = np.empty((CELLS - 2, CELLS - 2), np.uint8)
    for k in range(m):
        if not _refine_converged(gray, predicted[k], along, across, first, second):
            continue
        if not _sides_agree(second, predicted[k]):
            continue
        if _read_bits(gray, second, cells, ring, read) and (read == bits[k]).all():
            out[k] = second
            kept[k] = True
    return out, kept
