"""Cell-centred lattice in a box: one particle per cell, volume = cell size; optionally each particle moved at
random within its own cell (a disordered layout with the lattice's volumes)."""
import numpy as np


def cartesian(bounds: list[list[float]], counts: list[int], jitter: float = 0.0,
              seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """jitter: each coordinate moves by jitter x its cell's size x a draw uniform on [-1, 1) (numpy's
    default_rng(seed)); under 1/2 every particle stays inside its own cell, so off the box's sides and walls."""
    if not 0.0 <= jitter < 0.5:
        raise ValueError(f"jitter = {jitter} must lie in [0, 0.5)")
    axes = []
    sizes = []
    cell = 1.0
    for (lo, hi), n in zip(bounds, counts):
        dx = (hi - lo) / n
        axes.append(lo + (np.arange(n) + 0.5) * dx)
        sizes.append(dx)
        cell *= dx
    grids = np.meshgrid(*axes, indexing="ij")
    positions = np.column_stack([g.ravel() for g in grids])
    if jitter > 0.0:
        draws = np.random.default_rng(seed).uniform(-1.0, 1.0, positions.shape)
        positions = positions + jitter * np.asarray(sizes) * draws
    return positions, np.full(positions.shape[0], cell)
