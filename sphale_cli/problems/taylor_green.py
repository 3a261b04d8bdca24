"""Taylor-Green vortices: the paper's eqs. 12-16 (decaying, periodic on [0, L]^2)."""
import numpy as np


def taylor_green_fields(x: np.ndarray, t: float, length: float, speed: float, rho0: float, reynolds: float):
    """Analytic velocity (N x 2) and pressure (N) at time t; p in absolute terms (background 0)."""
    k = 2.0 * np.pi / length
    decay = np.exp(-8.0 * np.pi ** 2 / reynolds * speed / length * t)
    u = speed * np.sin(k * x[:, 0]) * np.cos(k * x[:, 1]) * decay
    v = -speed * np.cos(k * x[:, 0]) * np.sin(k * x[:, 1]) * decay
    p = 0.25 * rho0 * speed ** 2 * (np.cos(2 * k * x[:, 0]) + np.cos(2 * k * x[:, 1])) * decay ** 2
    return np.column_stack([u, v]), p


def kinetic_energy_ratio(t: float, length: float, speed: float, reynolds: float) -> float:
    """r(t) = E_k / E_k0 = exp(-16 pi^2 U0 t / (Re L))."""
    return float(np.exp(-16.0 * np.pi ** 2 * speed / (reynolds * length) * t))


def taylor_green_initial(x: np.ndarray, length: float, speed: float, rho0: float, reynolds: float, density_of_pressure):
    velocity, p = taylor_green_fields(x, 0.0, length, speed, rho0, reynolds)
    return density_of_pressure(p), velocity, None
