"""Particle values at arbitrary points (post-processing only; scipy is fine here)."""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree


def _cubic_spline_weight(q: np.ndarray) -> np.ndarray:
    w = np.where(q < 1.0, 1.0 - 1.5 * q ** 2 + 0.75 * q ** 3, 0.25 * np.clip(2.0 - q, 0.0, None) ** 3)
    return np.where(q < 2.0, w, 0.0)


def shepard(points: np.ndarray, positions: np.ndarray, values: np.ndarray, h: float,
            box: np.ndarray | None = None, lower: np.ndarray | None = None) -> np.ndarray:
    """Kernel-weighted (Shepard) average of the particle values within 2h of each point.

    box: period per axis (0 = not periodic), with lower the box origin; positions and points
    are then wrapped into the box so the tree sees the periodic distance.
    """
    positions = np.asarray(positions, float)
    points = np.asarray(points, float)
    periodic = box is not None and bool(np.any(box > 0))
    if periodic:
        # cKDTree wants every axis periodic: a non-periodic axis gets a period far beyond the data
        origin = np.where(box > 0, lower if lower is not None else 0.0, np.minimum(positions.min(0), points.min(0)))
        span = np.maximum(positions.max(0), points.max(0)) - origin
        size = np.where(box > 0, box, 4.0 * (span + 4.0 * h))
        positions = np.mod(positions - origin, size)
        points = np.mod(points - origin, size)
        tree = cKDTree(positions, boxsize=size)
        box = size
    else:
        tree = cKDTree(positions)
    out = np.empty(points.shape[0])
    for m, neighbours in enumerate(tree.query_ball_point(points, 2.0 * h)):
        if not neighbours:
            out[m] = np.nan
            continue
        d = np.linalg.norm(_min_image(positions[neighbours] - points[m], box if periodic else None), axis=1)
        w = _cubic_spline_weight(d / h)
        out[m] = np.dot(w, values[neighbours]) / w.sum() if w.sum() > 0 else np.nan
    return out


def _min_image(d: np.ndarray, box: np.ndarray | None) -> np.ndarray:
    return d if box is None else d - box * np.round(d / box)
