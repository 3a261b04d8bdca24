"""Conversions between conservative variables U = (rho, rho u[, rho E]) and primitives.

Reconstructed primitives are (rho, u[, p]): pressure, not energy, is the smooth
variable across a contact. Tait states have no energy column anywhere.
"""
import numba as nb
import numpy as np

from .eos import STIFFENED, stiffened_energy, stiffened_pressure, stiffened_sound_speed, tait_pressure_and_sound_speed


@nb.njit(cache=True)
def pressure_and_sound_speed(rho, u2, energy_column, eos_kind, eos):
    """(p, c) of one state; energy_column is rho E for the stiffened gas and ignored for Tait."""
    if eos_kind == STIFFENED:
        e = energy_column / rho - 0.5 * u2
        p = stiffened_pressure(rho, e, eos)
        return p, stiffened_sound_speed(rho, p, eos)
    return tait_pressure_and_sound_speed(rho, eos)


@nb.njit(cache=True, inline="always")
def _primitive_row(U, i, eos_kind, eos, prim, p, c):
    """Row i of prim, p and c from row i of U."""
    nvar = U.shape[1]
    energy = eos_kind == STIFFENED
    dim = nvar - 2 if energy else nvar - 1
    rho = U[i, 0]
    prim[i, 0] = rho
    u2 = 0.0
    for d in range(dim):
        ud = U[i, 1 + d] / rho
        prim[i, 1 + d] = ud
        u2 += ud * ud
    pi, ci = pressure_and_sound_speed(rho, u2, U[i, nvar - 1] if energy else 0.0, eos_kind, eos)
    if energy:
        prim[i, nvar - 1] = pi
    p[i] = pi
    c[i] = ci


@nb.njit(cache=True, parallel=True)
def primitives(U, eos_kind, eos):
    """prim (N x nprim), pressure (N), sound speed (N) from conservative U."""
    n, nvar = U.shape
    prim = np.empty((n, nvar))
    p = np.empty(n)
    c = np.empty(n)
    for i in nb.prange(n):
        _primitive_row(U, i, eos_kind, eos, prim, p, c)
    return prim, p, c


@nb.njit(cache=True, parallel=True)
def fields_of(VU, V, eos_kind, eos):
    """U = VU / V (N x nvar), then primitives(U), in one pass: numpy's broadcast division alone took 48 us at
    10,000 particles (its inner loop is three long), half of what the primitives take."""
    n, nvar = VU.shape
    U = np.empty((n, nvar))
    prim = np.empty((n, nvar))
    p = np.empty(n)
    c = np.empty(n)
    for i in nb.prange(n):
        for v in range(nvar):
            U[i, v] = VU[i, v] / V[i]
        _primitive_row(U, i, eos_kind, eos, prim, p, c)
    return U, prim, p, c


def conservative_from_primitive(rho, velocity, pressure, eos_kind, eos):
    """U rows from (rho, velocity N x D[, pressure]); numpy, used at set-up."""
    rho = np.asarray(rho, dtype=float)
    velocity = np.asarray(velocity, dtype=float)
    columns = [rho] + [rho * velocity[:, d] for d in range(velocity.shape[1])]
    if eos_kind == STIFFENED:
        e = np.array([stiffened_energy(r, q, eos) for r, q in zip(rho, pressure)])
        columns.append(rho * (e + 0.5 * (velocity ** 2).sum(axis=1)))
    return np.column_stack(columns)
