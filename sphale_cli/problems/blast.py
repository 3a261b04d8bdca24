"""A circular (1D: interval) region of one state inside another; r <= radius is inside."""
import numpy as np


def blast_initial(x: np.ndarray, centre, radius: float, inside, outside):
    """inside/outside: (density, velocity[D], pressure or None). Returns rho, velocity (N x D), pressure or None."""
    r = np.linalg.norm(x - np.asarray(centre, float)[None, :], axis=1)
    is_in = r <= radius
    rho = np.where(is_in, inside[0], outside[0])
    velocity = np.where(is_in[:, None], np.asarray(inside[1], float), np.asarray(outside[1], float))
    pressure = None if inside[2] is None else np.where(is_in, inside[2], outside[2])
    return rho, velocity, pressure


def uniform_initial(x: np.ndarray, state):
    n = x.shape[0]
    rho = np.full(n, state[0])
    velocity = np.tile(np.asarray(state[1], float), (n, 1))
    pressure = None if state[2] is None else np.full(n, state[2])
    return rho, velocity, pressure
