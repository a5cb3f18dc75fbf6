"""Figures of a run, from the per-iteration records (SI units throughout)."""

from __future__ import annotations

import numpy as np


def ise(errors: np.ndarray, times_s: np.ndarray) -> float:
    """Integral of the squared error over time (left Riemann sum with the measured steps)."""
    e = np.asarray(errors, dtype=float)
    t = np.asarray(times_s, dtype=float)
    if len(e) < 2:
        return 0.0
    return float(np.sum(e[:-1] ** 2 * np.diff(t)))


def total_variation(commands: np.ndarray) -> float:
    """Sum of the absolute changes of each command channel (columns of an (T, k) array)."""
    c = np.asarray(commands, dtype=float)
    if len(c) < 2:
        return 0.0
    return float(np.abs(np.diff(c, axis=0)).sum())


def path_length(points: np.ndarray) -> float:
    """Length of a polyline of (x, y) points [m]; 0 for fewer than two points."""
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum()) if len(p) > 1 else 0.0


def min_pairwise_distance(positions: np.ndarray) -> float:
    """Smallest centre distance between any two robots over a run: positions (T, N, 2)."""
    p = np.asarray(positions, dtype=float)
    if p.ndim != 3 or p.shape[1] < 2:
        return float("inf")
    d = np.linalg.norm(p[:, :, None, :] - p[:, None, :, :], axis=-1)
    n = p.shape[1]
    d[:, np.arange(n), np.arange(n)] = np.inf
    return float(d.min())
