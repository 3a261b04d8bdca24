"""Riemann solvers at a pair midpoint, one contract: normal flux G . n from two reconstructed states.

States are primitives q = (rho, u[, p]) on the two sides of the interface; n points
from the left (lower-index) particle to the right one; wn = w_ij . n is the normal
speed of the moving frame. The result is written to ``out`` (conservative rows).
"""
import numba as nb
import numpy as np

from .eos import STIFFENED, stiffened_energy, stiffened_sound_speed, tait_pressure_and_sound_speed


@nb.njit(cache=True, inline="always")
def closure(q, dim, eos_kind, eos):
    """(p, c, rho E) of primitives q; rho E is 0 for Tait; NaN sound speed marks an inadmissible state."""
    rho = q[0]
    if eos_kind == STIFFENED:
        p = q[dim + 1]
        if rho <= 0.0:
            return p, np.nan, np.nan
        u2 = 0.0
        for a in range(dim):
            u2 += q[1 + a] * q[1 + a]
        return p, stiffened_sound_speed(rho, p, eos), rho * (stiffened_energy(rho, p, eos) + 0.5 * u2)
    p, c = tait_pressure_and_sound_speed(rho, eos)
    return p, c, 0.0


@nb.njit(cache=True, inline="always")
def normal_flux(q, p, rho_e_total, n, wn, dim, energy, out):
    """H(U, w) . n = F(U) . n - (w . n) U; returns u . n."""
    rho = q[0]
    un = 0.0
    for a in range(dim):
        un += q[1 + a] * n[a]
    rel = un - wn
    out[0] = rho * rel
    for a in range(dim):
        out[1 + a] = rho * q[1 + a] * rel + p * n[a]
    if energy:
        out[dim + 1] = rho_e_total * rel + p * un
    return un


@nb.njit(cache=True, inline="always")
def _jump(qL, eL, qR, eR, dim, energy, v):
    """U_R - U_L for conservative row v."""
    if v == 0:
        return qR[0] - qL[0]
    if v <= dim:
        return qR[0] * qR[v] - qL[0] * qL[v]
    return eR - eL


RUSANOV = 0
RUSANOV_LOW_MACH = 1


@nb.njit(cache=True, inline="always")
def local_lax_friedrichs(qL, qR, n, wn, dim, eos_kind, eos, hL, hR, out, low_mach, mach_floor, extra_speed):
    """1/2 (H_L + H_R) . n - 1/2 S (U_R - U_L) with S = max(|u . n - wn| + c) over both sides, in the moving frame;
    hL, hR are scratch rows. Without low_mach this is Rusanov's flux, the paper's (scheme.flux = "rusanov"). With
    it (scheme.flux = "rusanov_low_mach") the momentum rows' dissipation is scaled to the flow speed:
    S_u = max(|u . n - wn|) + theta max(c) + extra_speed (never beyond S), theta = min(1, max(M, mach_floor)), M
    the larger local Mach number of the two states; the density (and energy) rows keep the full S. Weakly
    compressible flow lives at M ~ 0.1, where the full S ~ c dissipates the O(h^3) reconstruction jumps of the
    velocity at the sound speed (the low-Mach accuracy problem). extra_speed: the viscous damping speed, see
    rates.py."""
    energy = eos_kind == STIFFENED
    pL, cL, eL = closure(qL, dim, eos_kind, eos)
    pR, cR, eR = closure(qR, dim, eos_kind, eos)
    unL = normal_flux(qL, pL, eL, n, wn, dim, energy, hL)
    unR = normal_flux(qR, pR, eR, n, wn, dim, energy, hR)
    speed = max(abs(unL - wn) + cL, abs(unR - wn) + cR)
    speed_u = speed
    if low_mach:
        u2L = 0.0
        u2R = 0.0
        for a in range(dim):
            u2L += qL[1 + a] * qL[1 + a]
            u2R += qR[1 + a] * qR[1 + a]
        theta = min(1.0, max(np.sqrt(max(u2L / (cL * cL), u2R / (cR * cR))), mach_floor))
        speed_u = min(speed, max(abs(unL - wn), abs(unR - wn)) + theta * max(cL, cR) + extra_speed)
    for v in range(out.size):
        s = speed_u if 1 <= v <= dim else speed
        out[v] = 0.5 * (hL[v] + hR[v]) - 0.5 * s * _jump(qL, eL, qR, eR, dim, energy, v)
