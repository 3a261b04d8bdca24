"""Two-dimensional domains for particle layouts: an axis-aligned rectangle and a disc.

Both are frozen dataclasses with ``area``, ``contains(points)`` (closed set:
points on the boundary count as inside) and ``bounding_box()`` (a
:class:`Rectangle`; ``Rectangle.bounds`` gives the ``[[x0, x1], [y0, y1]]``
form taken by :func:`sphale_cli.layouts.cartesian.cartesian`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def _as_points(points) -> np.ndarray:
    pts = np.asarray(points, dtype=float)
    if pts.ndim == 1:
        pts = pts.reshape(1, -1)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"points must have shape (N, 2), got {np.shape(points)}")
    return pts


@dataclass(frozen=True)
class Rectangle:
    """Axis-aligned rectangle ``[lower[0], upper[0]] x [lower[1], upper[1]]``."""

    lower: tuple[float, float]
    upper: tuple[float, float]

    def __post_init__(self) -> None:
        lower = tuple(float(v) for v in self.lower)
        upper = tuple(float(v) for v in self.upper)
        if len(lower) != 2 or len(upper) != 2:
            raise ValueError("Rectangle corners must be 2-tuples")
        if not all(math.isfinite(v) for v in lower + upper):
            raise ValueError("Rectangle corners must be finite")
        if not (upper[0] > lower[0] and upper[1] > lower[1]):
            raise ValueError(f"Rectangle needs upper > lower, got {lower} .. {upper}")
        object.__setattr__(self, "lower", lower)
        object.__setattr__(self, "upper", upper)

    @property
    def size(self) -> tuple[float, float]:
        return (self.upper[0] - self.lower[0], self.upper[1] - self.lower[1])

    @property
    def area(self) -> float:
        lx, ly = self.size
        return lx * ly

    @property
    def bounds(self) -> list[list[float]]:
        """``[[x0, x1], [y0, y1]]``, the form used by ``cartesian``."""
        return [[self.lower[0], self.upper[0]], [self.lower[1], self.upper[1]]]

    def contains(self, points) -> np.ndarray:
        pts = _as_points(points)
        lo = np.asarray(self.lower)
        hi = np.asarray(self.upper)
        return np.all((pts >= lo) & (pts <= hi), axis=1)

    def bounding_box(self) -> "Rectangle":
        return self


@dataclass(frozen=True)
class Disc:
    """Closed disc of the given centre and radius."""

    centre: tuple[float, float]
    radius: float

    def __post_init__(self) -> None:
        centre = tuple(float(v) for v in self.centre)
        radius = float(self.radius)
        if len(centre) != 2 or not all(math.isfinite(v) for v in centre):
            raise ValueError("Disc centre must be a finite 2-tuple")
        if not (math.isfinite(radius) and radius > 0.0):
            raise ValueError(f"Disc radius must be positive, got {self.radius}")
        object.__setattr__(self, "centre", centre)
        object.__setattr__(self, "radius", radius)

    @property
    def area(self) -> float:
        return math.pi * self.radius**2

    def contains(self, points) -> np.ndarray:
        d = _as_points(points) - np.asarray(self.centre)
        return np.einsum("ij,ij->i", d, d) <= self.radius**2

    def bounding_box(self) -> Rectangle:
        cx, cy = self.centre
        r = self.radius
        return Rectangle((cx - r, cy - r), (cx + r, cy + r))
