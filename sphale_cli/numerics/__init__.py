"""Numerical kernels: numpy and numba only, no configuration, no files, no printing."""
