"""Equations of state as plain functions of a kind code and a parameter vector.

TAIT params: (rho0, c0, gamma, p0).  STIFFENED params: (gamma, pc).
Energy is carried only by the stiffened gas; Tait kernels never touch it.
"""
import math

import numba as nb
import numpy as np

TAIT = 0
STIFFENED = 1


@nb.njit(cache=True)
def tait_pressure(rho, params):
    rho0, c0, gamma, p0 = params[0], params[1], params[2], params[3]
    return rho0 * c0 * c0 / gamma * ((rho / rho0) ** gamma - 1.0) + p0


@nb.njit(cache=True)
def tait_sound_speed(rho, params):
    rho0, c0, gamma = params[0], params[1], params[2]
    return c0 * (rho / rho0) ** (0.5 * (gamma - 1.0))


@nb.njit(cache=True, inline="always")
def tait_water_pressure_and_sound_speed(rho, params, scale):
    """tait_pressure_and_sound_speed for gamma = 7 (water, and every case here), scale = rho0 c0^2 / gamma given,
    so that a pair kernel forms it once (its stores might alias params, so the compiler cannot hoist it). The
    products numba's integer power forms (ratio^7 = ratio^3 ratio^4), without its loop: 16% off the 2D pair
    kernel."""
    if rho <= 0.0:
        return np.nan, np.nan
    ratio = rho / params[0]
    square = ratio * ratio
    cube = ratio * square
    return scale * (cube * (square * square) - 1.0) + params[3], params[1] * cube


@nb.njit(cache=True, inline="always")
def tait_pressure_and_sound_speed(rho, params):
    """Both with one power: c^2 = dp/drho = c0^2 (rho/rho0)^(gamma - 1). NaN for rho <= 0: such a state is
    inadmissible, and NaN makes the detectors see it."""
    rho0, c0, gamma, p0 = params[0], params[1], params[2], params[3]
    if rho <= 0.0:
        return np.nan, np.nan
    if gamma == 7.0:
        return tait_water_pressure_and_sound_speed(rho, params, rho0 * c0 * c0 / gamma)
    ratio = rho / rho0
    ig = int(gamma)
    if ig == gamma and 0 < ig <= 16:
        power = ratio ** ig  # repeated multiplication: several times cheaper than pow()
        if ig % 2 == 1:
            # c = c0 ratio^((gamma - 1) / 2) is an integer power too (gamma = 7: ratio^3): no division, no root
            return rho0 * c0 * c0 / gamma * (power - 1.0) + p0, c0 * ratio ** ((ig - 1) // 2)
    else:
        power = ratio ** gamma
    return rho0 * c0 * c0 / gamma * (power - 1.0) + p0, c0 * np.sqrt(power / ratio)


@nb.njit(cache=True)
def tait_density(p, params):
    rho0, c0, gamma, p0 = params[0], params[1], params[2], params[3]
    return rho0 * ((p - p0) * gamma / (rho0 * c0 * c0) + 1.0) ** (1.0 / gamma)


@nb.njit(cache=True)
def stiffened_pressure(rho, e, params):
    gamma, pc = params[0], params[1]
    return (gamma - 1.0) * rho * e - gamma * pc


@nb.njit(cache=True)
def stiffened_energy(rho, p, params):
    gamma, pc = params[0], params[1]
    return (p + gamma * pc) / ((gamma - 1.0) * rho)


@nb.njit(cache=True)
def stiffened_sound_speed(rho, p, params):
    """NaN where p + pc <= 0: such a state is inadmissible, and NaN makes the detectors see it."""
    gamma, pc = params[0], params[1]
    arg = gamma * (p + pc) / rho
    if arg > 0.0:
        return math.sqrt(arg)
    return np.nan


@nb.njit(cache=True, inline="always")
def _momentum_squared(VU, i):
    """|V rho u|^2 of particle i."""
    total = 0.0
    for d in range(1, VU.shape[1]):
        total += VU[i, d] * VU[i, d]
    return total


@nb.njit(cache=True, inline="always")
def _stored_and_kinetic(VU, V, i, rho0, stiffness, p0, gamma, whole, over_exponent):
    """Particle i's share of tait_mechanical_energy; whole: gamma as an integer, 0 where it is none."""
    mass = VU[i, 0]
    momentum2 = _momentum_squared(VU, i)
    per_mass = 1.0 / mass
    inverse = V[i] * rho0 * per_mass  # 1 / x
    x = mass / (V[i] * rho0)
    if whole == 7:  # water, and every case here
        cube = x * x * x
        compression = (cube * cube - 1.0) * over_exponent
    elif whole > 1:
        power = x
        for _ in range(whole - 2):
            power *= x
        compression = (power - 1.0) * over_exponent
    elif gamma == 1.0:
        compression = np.log(x)
    else:
        compression = (x ** (gamma - 1.0) - 1.0) * over_exponent
    stored = stiffness * (compression + inverse - 1.0) + p0 / rho0 * (1.0 - inverse)
    return 0.5 * momentum2 * per_mass + mass * stored


@nb.njit(cache=True)
def tait_mechanical_energy(VU, V, params):
    """The kinetic energy of the particles plus the energy the Tait EOS stores in their compression, sum_i m_i
    (|u_i|^2 / 2 + e(rho_i)) with de = p d(1/rho). Neither the Euler equations nor viscosity can raise it in a
    scene that nothing drives (no body force, no moving wall): with x = rho / rho0 and B = rho0 c0^2 / gamma,

        e = B / rho0 ((x^(gamma - 1) - 1) / (gamma - 1) + 1 / x - 1) + p0 / rho0 (1 - 1 / x),

    whose first part is never negative (zero at rest density, B / rho0 ln x + 1 / x - 1 for gamma = 1). A serial
    sum, the same on any number of threads: 10,000 particles in about 80 us (0.5% of a Taylor-Green step at that
    size), where pow() took 320; an integer gamma takes repeated multiplication, as tait_pressure_and_sound_speed
    does."""
    rho0, c0, gamma, p0 = params[0], params[1], params[2], params[3]
    stiffness = c0 * c0 / gamma
    whole = int(gamma)
    if whole != gamma or whole > 16:
        whole = 0
    over_exponent = 1.0 / (gamma - 1.0) if gamma != 1.0 else 0.0
    total = 0.0
    for i in range(V.size):
        total += _stored_and_kinetic(VU, V, i, rho0, stiffness, p0, gamma, whole, over_exponent)
    return total


@nb.njit(cache=True)
def fastest_particle(VU):
    """The particle of the largest kinetic energy |V rho u|^2 / (V rho) (the first NaN, if any)."""
    most = -1.0
    fastest = 0
    for i in range(VU.shape[0]):
        kinetic = _momentum_squared(VU, i) / VU[i, 0]
        if not kinetic <= most:
            if kinetic != kinetic:
                return i
            most = kinetic
            fastest = i
    return fastest
