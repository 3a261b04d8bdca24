"""Low-Mach preconditioning of a steady state's pseudo-time (Chorin 1967; Turkel 1987), for the Tait EOS.

A weakly compressible flow at M = |u| / c ~ 0.1 steps at the sound speed, h / (c + |u|), while its steady state is
reached at the pace of the flow, h / |u|: most of its steps serve sound waves the steady state has no use for. In
pseudo-time the continuity rate may be scaled by beta = (c' / c0)^2 and the velocity rate kept,

    d(V rho)/dtau = beta R_rho,     V rho du/dtau = R_m - u R_rho        (R the rates of V rho and V rho u),

that is, in the conservative rows, R_rho -> beta R_rho and R_m -> R_m + (beta - 1) u R_rho. This map of the
rates is invertible for beta > 0, so its steady states (R = 0) are the scheme's own; only the way there changes.
The sound waves then run at about c' instead of c: in 1D the preconditioned Euler system has the wave speeds

    lambda = ((1 + beta) u +- sqrt((1 - beta)^2 u^2 + 4 beta c^2)) / 2,

which is u +- c at beta = 1, and about c' for |u| << c'. The fluxes are not touched, so the dissipation, and with
it the steady state, stays as it was; the mass row's dissipation, at the full sound speed, is scaled by beta with
the rest of that row. c' must stay well above the flow speed: the pseudo-acoustic waves then still carry the
pressure across the domain faster than the flow moves (the pseudo-time Mach number stays below 1).

The energy row of the stiffened gas is left out: its pressure is not a function of the density alone.
"""
import numba as nb
import numpy as np


@nb.njit(cache=True, parallel=True)
def precondition_rates(active, beta, prim, dVU):
    """dVU[i] <- the preconditioned rates of the particles in active: the mass row times beta, the momentum rows
    plus (beta - 1) u_i times the mass row, so that the velocity's rate is unchanged."""
    dim = prim.shape[1] - 1
    for m in nb.prange(active.size):
        i = active[m]
        mass = dVU[i, 0]
        dVU[i, 0] = beta * mass
        for a in range(dim):
            dVU[i, 1 + a] += (beta - 1.0) * prim[i, 1 + a] * mass


@nb.njit(cache=True, inline="always")
def wave_speed(speed, sound_speed, beta):
    """The fastest preconditioned wave at flow speed |u| = speed and sound speed c: |u| + c at beta = 1."""
    return 0.5 * ((1.0 + beta) * speed + np.sqrt((1.0 - beta) ** 2 * speed * speed
                                                 + 4.0 * beta * sound_speed * sound_speed))
