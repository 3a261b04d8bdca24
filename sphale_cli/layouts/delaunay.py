"""Unstructured layouts: barycentres of a Delaunay triangulation, and random perturbation.

:func:`delaunay_barycentres` fills a :class:`Rectangle` or :class:`Disc` with a
quasi-uniform set of generator points of nominal spacing ``s``, triangulates
it with :class:`scipy.spatial.Delaunay` and returns one particle per triangle,
at its barycentre, with the triangle area as volume.

Generator points
    * boundary: equally spaced on the circle (``n_b = max(3, round(2 pi R / s))``)
      or on each edge of the rectangle (``max(1, round(L / s))`` segments per
      edge, corners included), not jittered;
    * interior: a hexagonal (equilateral-triangle) lattice of spacing ``s``
      centred on the domain centre, each point moved by a seeded random vector
      uniform in a disc of radius ``JITTER * s`` (``JITTER = 0.12``); points that
      end up less than ``0.5 s`` from the boundary are dropped.

Spacing
    A triangle of a hexagonal lattice of spacing ``s`` has area
    ``sqrt(3)/4 s^2``; for one particle per ``dx^2`` this gives
    ``s = dx * sqrt(4 / sqrt(3)) ~= 1.5197 dx`` (:data:`GENERATOR_SPACING_FACTOR`).
    The number of particles is then ``~ area / dx^2`` (a triangulation of ``P``
    points with ``P_h`` on the hull has ``2 P - 2 - P_h`` triangles).  For
    ``R = 0.1`` and ``dx = 6.5e-4``: 37,463 generator points, 74,288 particles (seed 0).

Area
    Triangles with area below ``1e-10 s^2`` are dropped (there are normally
    none).  The triangles tile the convex hull of the generator points:

    * rectangle: the rectangle itself, so the volumes sum to its area up to
      round-off;
    * disc: the inscribed regular ``n_b``-gon, whose area falls short of
      ``pi R^2`` by the relative deficit
      ``1 - sin(2 pi / n_b) / (2 pi / n_b) ~= (2 pi / n_b)^2 / 6 ~= s^2 / (6 R^2)
      ~= 0.385 dx^2 / R^2`` (:func:`disc_area_deficit`): 1.6e-5 for
      ``R = 0.1, dx = 6.5e-4``; 1.6e-3 for ``R = 0.01``.

:func:`perturbed` displaces every particle of any layout by a seeded random
vector of length at most ``amplitude * sqrt(V)`` and pulls escaped particles
back into the domain.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.spatial import Delaunay

from .domains import Disc, Rectangle

GENERATOR_SPACING_FACTOR = math.sqrt(4.0 / math.sqrt(3.0))
"""Generator spacing over particle spacing, ``s / dx = sqrt(4 / sqrt(3))``."""

JITTER = 0.12
"""Interior generator jitter radius, in units of ``s``."""

BOUNDARY_CLEARANCE = 0.5
"""Minimum distance of interior generators from the boundary, in units of ``s``."""

DEGENERATE_AREA = 1e-10
"""Triangles below ``DEGENERATE_AREA * s^2`` are dropped."""


def _check_spacing(spacing: float) -> float:
    spacing = float(spacing)
    if not (math.isfinite(spacing) and spacing > 0.0):
        raise ValueError(f"spacing must be positive, got {spacing}")
    return spacing


def disc_boundary_count(disc: Disc, spacing: float) -> int:
    """Number of boundary generators on the circle for particle spacing ``spacing``."""
    s = _check_spacing(spacing) * GENERATOR_SPACING_FACTOR
    return max(3, int(round(2.0 * math.pi * disc.radius / s)))


def disc_area_deficit(disc: Disc, spacing: float) -> float:
    """Relative area deficit ``1 - sum(V) / (pi R^2)`` of the Delaunay layout of a disc.

    The area of the inscribed regular ``n_b``-gon is
    ``(n_b / 2) R^2 sin(2 pi / n_b)``; the deficit is
    ``1 - sin(a) / a`` with ``a = 2 pi / n_b``, i.e. ``~ a^2 / 6 ~= s^2 / (6 R^2)``.
    """
    a = 2.0 * math.pi / disc_boundary_count(disc, spacing)
    return 1.0 - math.sin(a) / a


def _hex_lattice(centre: np.ndarray, half_extent: np.ndarray, s: float) -> np.ndarray:
    """Hexagonal lattice of spacing ``s`` through ``centre`` covering the box ``centre +- half_extent``."""
    dy = s * math.sqrt(3.0) / 2.0
    nj = int(math.ceil(half_extent[1] / dy)) + 1
    ni = int(math.ceil(half_extent[0] / s)) + 1
    j = np.arange(-nj, nj + 1)
    i = np.arange(-ni, ni + 1)
    ii, jj = np.meshgrid(i, j, indexing="xy")
    x = (ii + 0.5 * (jj % 2)) * s
    y = jj * dy
    return centre + np.column_stack((x.ravel(), y.ravel()))


def _jitter(points: np.ndarray, amplitude: float, rng: np.random.Generator) -> np.ndarray:
    """Move each point by a random vector uniform in a disc of radius ``amplitude``."""
    n = points.shape[0]
    rho = amplitude * np.sqrt(rng.random(n))
    phi = 2.0 * np.pi * rng.random(n)
    return points + np.column_stack((rho * np.cos(phi), rho * np.sin(phi)))


def _edge_points(a: np.ndarray, b: np.ndarray, s: float) -> np.ndarray:
    """Points from ``a`` (included) towards ``b`` (excluded) at spacing ``~ s``."""
    n = max(1, int(round(np.linalg.norm(b - a) / s)))
    t = np.arange(n) / n
    return a + t[:, None] * (b - a)


def generator_points(domain: Rectangle | Disc, s: float, seed: int = 0) -> np.ndarray:
    """Boundary plus jittered hexagonal interior points of spacing ``s`` (see the module docstring)."""
    s = _check_spacing(s)
    rng = np.random.default_rng(seed)
    clearance = BOUNDARY_CLEARANCE * s
    if isinstance(domain, Disc):
        c = np.asarray(domain.centre)
        R = domain.radius
        n_b = max(3, int(round(2.0 * math.pi * R / s)))
        phi = 2.0 * np.pi * np.arange(n_b) / n_b
        boundary = c + R * np.column_stack((np.cos(phi), np.sin(phi)))
        interior = _jitter(_hex_lattice(c, np.array([R, R]), s), JITTER * s, rng)
        d = interior - c
        interior = interior[np.einsum("ij,ij->i", d, d) <= (R - clearance) ** 2]
    elif isinstance(domain, Rectangle):
        lo = np.asarray(domain.lower)
        hi = np.asarray(domain.upper)
        corners = [lo, np.array([hi[0], lo[1]]), hi, np.array([lo[0], hi[1]])]
        boundary = np.concatenate(
            [_edge_points(corners[m], corners[(m + 1) % 4], s) for m in range(4)]
        )
        centre = 0.5 * (lo + hi)
        interior = _jitter(_hex_lattice(centre, 0.5 * (hi - lo), s), JITTER * s, rng)
        keep = np.all((interior >= lo + clearance) & (interior <= hi - clearance), axis=1)
        interior = interior[keep]
    else:
        raise TypeError(f"unsupported domain {domain!r}")
    return np.concatenate((boundary, interior))


def triangle_areas(points: np.ndarray, simplices: np.ndarray) -> np.ndarray:
    a, b, c = (points[simplices[:, m]] for m in range(3))
    ab, ac = b - a, c - a
    return 0.5 * np.abs(ab[:, 0] * ac[:, 1] - ab[:, 1] * ac[:, 0])


def delaunay_barycentres(
    domain: Rectangle | Disc, spacing: float, seed: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """Triangle barycentres ``(N, 2)`` and areas ``(N,)`` of a Delaunay layout of ``domain``.

    ``spacing`` is the particle spacing ``dx`` (one particle per ``dx^2`` on
    average); the generator spacing is ``s = dx sqrt(4 / sqrt(3))``.  The
    volumes sum to the rectangle's area up to round-off, and to the disc's area
    less the relative deficit :func:`disc_area_deficit` ``~= s^2 / (6 R^2)``.
    Deterministic for a given ``seed``.
    """
    s = _check_spacing(spacing) * GENERATOR_SPACING_FACTOR
    points = generator_points(domain, s, seed)
    tri = Delaunay(points)
    if tri.coplanar.size:
        raise RuntimeError(f"Delaunay dropped {len(tri.coplanar)} generator points")
    simplices = tri.simplices
    areas = triangle_areas(points, simplices)
    keep = areas >= DEGENERATE_AREA * s * s
    simplices, areas = simplices[keep], areas[keep]
    positions = points[simplices].mean(axis=1)
    return positions, areas


def _pull_back(domain: Rectangle | Disc, moved: np.ndarray) -> np.ndarray:
    """Reflect points that left ``domain`` across its boundary, then clip what is still outside.

    Both steps only bring a point closer to any point of the (convex) domain,
    so the displacement from the original position never grows.
    """
    if isinstance(domain, Rectangle):
        lo = np.asarray(domain.lower)
        hi = np.asarray(domain.upper)
        moved = np.where(moved < lo, 2.0 * lo - moved, moved)
        moved = np.where(moved > hi, 2.0 * hi - moved, moved)
        return np.clip(moved, lo, hi)
    if isinstance(domain, Disc):
        c = np.asarray(domain.centre)
        R = domain.radius
        d = moved - c
        r = np.hypot(d[:, 0], d[:, 1])
        out = r > R
        if np.any(out):
            target = np.clip(2.0 * R - r[out], 0.0, R)
            d[out] *= (target / r[out])[:, None]
            moved = c + d
        # round-off may leave a point a few ulps outside the circle
        for _ in range(8):
            outside = ~domain.contains(moved)
            if not np.any(outside):
                break
            moved[outside] = c + (moved[outside] - c) * (1.0 - 4.0 * np.finfo(float).eps)
        return moved
    raise TypeError(f"unsupported domain {domain!r}")


def perturbed(
    positions: np.ndarray,
    volumes: np.ndarray,
    amplitude: float,
    seed: int,
    domain: Rectangle | Disc | None,
) -> tuple[np.ndarray, np.ndarray]:
    """Randomly displaced copy of a layout; volumes unchanged (copied).

    Particle ``i`` moves by ``amplitude * sqrt(V_i) * f * (cos phi, sin phi)``
    with ``f`` and ``phi / (2 pi)`` uniform on ``[0, 1)``, drawn from
    ``numpy.random.default_rng(seed)``.  Particles that leave ``domain`` are
    reflected back across its boundary (and clipped onto it if still
    outside), which never lengthens the displacement.  ``domain=None`` skips the
    pull-back.
    """
    amplitude = float(amplitude)
    if not (math.isfinite(amplitude) and amplitude >= 0.0):
        raise ValueError(f"amplitude must be non-negative, got {amplitude}")
    positions = np.asarray(positions, dtype=float)
    volumes = np.asarray(volumes, dtype=float)
    if positions.ndim != 2 or positions.shape[1] != 2 or volumes.shape != positions.shape[:1]:
        raise ValueError("positions must be (N, 2) and volumes (N,)")
    rng = np.random.default_rng(seed)
    n = positions.shape[0]
    length = amplitude * np.sqrt(volumes) * rng.random(n)
    phi = 2.0 * np.pi * rng.random(n)
    moved = positions + length[:, None] * np.column_stack((np.cos(phi), np.sin(phi)))
    if domain is not None:
        moved = _pull_back(domain, moved)
    return moved, volumes.copy()
