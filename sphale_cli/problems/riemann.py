"""Piecewise-constant Riemann data split at x = interface (x <= interface is left)."""
import numpy as np


def riemann_initial(x: np.ndarray, interface: float, left, right):
    """left/right: (density, velocity[D], pressure or None). Returns rho, velocity (N x D), pressure or None."""
    is_left = x[:, 0] <= interface
    rho = np.where(is_left, left[0], right[0])
    velocity = np.where(is_left[:, None], np.asarray(left[1], float), np.asarray(right[1], float))
    pressure = None
    if left[2] is not None:
        pressure = np.where(is_left, left[2], right[2])
    return rho, velocity, pressure
