"""The collision monitor's geometry of every pair of robots, compiled (:mod:`stack.compiled`):
which circles meet, and who is in whose lane. Imported by the monitor when it is built, so
that a config naming the circle rules loads without it; compiled ahead of time with the other
kernels, so that a run under the circle rules imports no numba."""

from __future__ import annotations

import math

import numpy as np

from stack.compiled import entry


@entry(
    "Tuple((i8[:, ::1], i8[:, ::1]))(f8[:, ::1], b1[::1], f8[::1], f8[::1], b1[:, :, :, ::1], "
    "b1[:, ::1], b1[:, ::1], f8, f8, f8, f8, f8, f8)"
)
def circles_and_lanes(
    poses, seen, drift, heading_sign, engaged, side_latched, exempt, front, rear, meet, part, reach, min_gap
):
    """The geometry of every pair, compiled: which circles meet, and who is in whose lane.

    Updates ``engaged[i, j, a, b]`` (circle a of i meets circle b of j, 0 front
    and 1 rear, with hysteresis: set below ``meet``, cleared beyond ``part``)
    and ends the ``exempt``ions of pairs whose circles have parted. Returns, as (k, 2)
    arrays of indices, the pairs i < j, both seen, with meeting circles (or a latched side approach,
    seen or not), and the pairs (i, j), i seen, where j's body is in the lane i
    drives into: within ``reach`` (two body radii) of the line i travels along,
    and less than ``reach + min_gap`` ahead, so that driving on would close the
    gap. A robot that is not seen stands in the lanes at its last pose, every
    distance to it shortened by its ``drift`` [m], how far it may have gone
    since; the circle rules, which need its heading and its motion, leave it out.
    """
    n = poses.shape[0]
    centres = np.empty((n, 2, 2))
    for i in range(n):
        c, s = math.cos(poses[i, 2]), math.sin(poses[i, 2])
        centres[i, 0, 0] = poses[i, 0] + front * c
        centres[i, 0, 1] = poses[i, 1] + front * s
        centres[i, 1, 0] = poses[i, 0] - rear * c
        centres[i, 1, 1] = poses[i, 1] - rear * s
    pairs = np.empty((n * n, 2), np.int64)
    lane = np.empty((n * n, 2), np.int64)
    n_pairs = 0
    n_lane = 0
    for i in range(n):
        tx = heading_sign[i] * math.cos(poses[i, 2])
        ty = heading_sign[i] * math.sin(poses[i, 2])
        for j in range(n):
            if i == j:
                continue
            touching = False
            for a in range(2):
                for b in range(2):
                    gap = math.hypot(centres[i, a, 0] - centres[j, b, 0], centres[i, a, 1] - centres[j, b, 1])
                    on = (engaged[i, j, a, b] or gap < meet) and gap <= part
                    engaged[i, j, a, b] = on
                    touching = touching or on
            if not touching:
                exempt[i, j] = False
            if i < j and ((touching and seen[i] and seen[j]) or side_latched[i, j]):
                pairs[n_pairs, 0] = i
                pairs[n_pairs, 1] = j
                n_pairs += 1
            ox = poses[j, 0] - poses[i, 0]
            oy = poses[j, 1] - poses[i, 1]
            along = ox * tx + oy * ty
            across = abs(ox * ty - oy * tx) - drift[j]
            ahead = along + drift[j] > 0.0 and along - drift[j] < reach + min_gap
            if seen[i] and ahead and across < reach:
                lane[n_lane, 0] = i
                lane[n_lane, 1] = j
                n_lane += 1
    return pairs[:n_pairs].copy(), lane[:n_lane].copy()
