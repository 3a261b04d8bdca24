"""Monaghan-Lattanzio cubic spline kernel, support 2h, normalised in 1D and 2D."""
import math

import numba as nb

_SIGMA_1D = 2.0 / 3.0
_SIGMA_2D = 10.0 / (7.0 * math.pi)

SUPPORT = 2.0  # kernel radius in units of h


@nb.njit(cache=True, inline="always")
def sigma(h, dim):
    if dim == 1:
        return _SIGMA_1D / h
    return _SIGMA_2D / (h * h)


@nb.njit(cache=True)
def kernel_value(r, h, dim):
    q = r / h
    if q >= 2.0:
        return 0.0
    if q < 1.0:
        return sigma(h, dim) * (1.0 - 1.5 * q * q + 0.75 * q * q * q)
    t = 2.0 - q
    return sigma(h, dim) * 0.25 * t * t * t


@nb.njit(cache=True)
def kernel_derivative(r, h, dim):
    """dW/dr (<= 0): the gradient magnitude is its absolute value."""
    q = r / h
    if q >= 2.0:
        return 0.0
    if q < 1.0:
        return sigma(h, dim) / h * (-3.0 * q + 2.25 * q * q)
    t = 2.0 - q
    return -sigma(h, dim) / h * 0.75 * t * t
