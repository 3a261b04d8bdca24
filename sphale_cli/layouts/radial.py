"""Concentric-ring layout of a disc.

``K = round(R / dx)`` rings; the radial spacing is adjusted to ``h = R / K``
(``h = dx`` when ``R / dx`` is an integer, otherwise within ``dx / (2 R)``
relative), so that the rings tile the disc exactly:

* ring ``k = 0 .. K-1`` sits at ``r_k = (k + 1/2) h`` (the last one ``h / 2``
  inside the edge) and represents the annulus ``[k h, (k + 1) h]``;
* it carries ``n_k = max(1, round(2 pi r_k / h)) = round(pi (2k + 1))``
  particles (3, 9, 16, 22, 28, ...) equally spaced in angle, so the arc spacing
  is ``h`` to within ``h / (2 r_k)``;
* odd rings are rotated by half their angular spacing, so that consecutive rings
  do not line up radially along ``theta = 0``;
* each particle's volume is the annulus area over ``n_k``,
  ``pi h^2 (2k + 1) / n_k`` (``h^2`` to within ``1 / (2 n_k)``), and the volumes
  sum to ``pi h^2 K^2 = pi R^2`` up to round-off.

The number of particles is ``sum_k n_k ~= pi K^2 ~= pi R^2 / dx^2``; for
``R = 0.1`` and ``dx = 5.9e-4``, ``K = 169`` and ``N = 89,727``.
"""
from __future__ import annotations

import math

import numpy as np

from .domains import Disc


def ring_counts(n_rings: int) -> np.ndarray:
    """Particles per ring, ``n_k = max(1, round(pi (2k + 1)))`` for ``k < n_rings``."""
    k = np.arange(n_rings)
    return np.maximum(1, np.rint(np.pi * (2 * k + 1))).astype(np.int64)


def radial(disc: Disc, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """Positions ``(N, 2)`` and volumes ``(N,)`` of the ring layout of ``disc``.

    ``spacing`` is the nominal particle spacing ``dx``; the actual radial
    spacing is ``h = R / round(R / dx)`` (see the module docstring).  Particles
    are ordered ring by ring from the centre outwards, counter-clockwise in each
    ring.
    """
    spacing = float(spacing)
    if not (math.isfinite(spacing) and spacing > 0.0):
        raise ValueError(f"spacing must be positive, got {spacing}")
    R = disc.radius
    n_rings = max(1, int(round(R / spacing)))
    h = R / n_rings

    k = np.arange(n_rings)
    counts = ring_counts(n_rings)
    radii = (k + 0.5) * h
    annulus = np.pi * h * h * (2 * k + 1)  # pi ((k+1)^2 - k^2) h^2

    ring = np.repeat(k, counts)
    n = counts[ring]
    first = np.concatenate(([0], np.cumsum(counts)[:-1]))
    j = np.arange(ring.size) - first[ring]
    theta = (2.0 * np.pi / n) * (j + 0.5 * (ring % 2))

    r = radii[ring]
    cx, cy = disc.centre
    positions = np.column_stack((cx + r * np.cos(theta), cy + r * np.sin(theta)))
    volumes = annulus[ring] / n
    return positions, volumes
