"""Cell-centred lattice in a box: one particle per cell, volume = cell size."""
import numpy as np


def cartesian(bounds: list[list[float]], counts: list[int]) -> tuple[np.ndarray, np.ndarray]:
    axes = []
    cell = 1.0
    for (lo, hi), n in zip(bounds, counts):
        dx = (hi - lo) / n
        axes.append(lo + (np.arange(n) + 0.5) * dx)
        cell *= dx
    grids = np.meshgrid(*axes, indexing="ij")
    positions = np.column_stack([g.ravel() for g in grids])
    return positions, np.full(positions.shape[0], cell)
