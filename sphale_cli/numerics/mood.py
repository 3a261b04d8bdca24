"""MOOD detectors (paper sec. 4): physical (PAD) and numerical (NAD) admissibility.

The NAD is the relaxed discrete maximum principle of eqs. 10-11 on every conservative
variable, against the solution the Runge-Kutta stage started from, over the particle
and its neighbours (or, as the caller chooses, over that solution and the step's start,
which an SSP stage blends back in: the bounds of both, merged).
"""
import numba as nb
import numpy as np

from .eos import STIFFENED

PAD_OK = 0
PAD_NOT_FINITE = 1
PAD_DENSITY = 2
PAD_PRESSURE = 3  # p + pc <= 0 (stiffened gas)
PAD_VOLUME = 4
PAD_REASONS = {PAD_NOT_FINITE: "non-finite value", PAD_DENSITY: "density <= 0",
               PAD_PRESSURE: "p + pc <= 0 (no real sound speed)", PAD_VOLUME: "volume <= 0"}


@nb.njit(cache=True, parallel=True)
def local_bounds(start, index, U):
    """Per particle and variable: min and max of U over the particle and its neighbours."""
    n = start.size - 1
    nvar = U.shape[1]
    lower = np.empty((n, nvar))
    upper = np.empty((n, nvar))
    for i in nb.prange(n):
        for v in range(nvar):
            lo = U[i, v]
            hi = U[i, v]
            for k in range(start[i], start[i + 1]):
                x = U[index[k], v]
                lo = min(lo, x)
                hi = max(hi, x)
            lower[i, v] = lo
            upper[i, v] = hi
    return lower, upper


@nb.njit(cache=True, inline="always")
def admissibility(i, VU, V, x, eos_kind, eos):
    """PAD code of the state of particle i (PAD_OK when admissible)."""
    nvar = VU.shape[1]
    if not np.isfinite(V[i]):
        return PAD_NOT_FINITE
    for v in range(nvar):
        if not np.isfinite(VU[i, v]):
            return PAD_NOT_FINITE
    for a in range(x.shape[1]):
        if not np.isfinite(x[i, a]):
            return PAD_NOT_FINITE
    if V[i] <= 0.0:
        return PAD_VOLUME
    rho = VU[i, 0] / V[i]
    if rho <= 0.0:
        return PAD_DENSITY
    if eos_kind == STIFFENED:
        gamma, pc = eos[0], eos[1]
        dim = nvar - 2
        kinetic = 0.0
        for a in range(dim):
            kinetic += VU[i, 1 + a] * VU[i, 1 + a]
        rho_e = (VU[i, nvar - 1] - 0.5 * kinetic / VU[i, 0]) / V[i]
        if not (gamma - 1.0) * (rho_e - pc) > 0.0:
            return PAD_PRESSURE
    return PAD_OK


@nb.njit(cache=True, parallel=True)
def first_inadmissible(particles, VU, V, x, eos_kind, eos):
    """(particle, PAD code) of the first inadmissible particle among particles (ascending), or (-1, PAD_OK)."""
    codes = np.empty(particles.size, dtype=np.int64)
    for a in nb.prange(particles.size):
        codes[a] = admissibility(particles[a], VU, V, x, eos_kind, eos)
    for a in range(particles.size):
        if codes[a] != PAD_OK:
            return particles[a], codes[a]
    return -1, PAD_OK


def inadmissible(particles, VU, V, x, eos_kind, eos):
    """(particle, reason) of the first inadmissible particle among particles (ascending), None if all are."""
    particle, code = first_inadmissible(particles, VU, V, x, eos_kind, eos)
    return None if code == PAD_OK else (int(particle), PAD_REASONS[code])


@nb.njit(cache=True, inline="always")
def within_bounds(i, v, VU, V, lower, upper, delta_abs, delta_rel, source_shift):
    """Whether variable v of particle i's state VU / V keeps to the relaxed bounds of eqs. 10-11 (not if NaN).

    source_shift[v] widens them by the largest change a source term (body force) can make in
    this stage: the maximum principle holds for transport and diffusion, not for a fluid that a
    body force accelerates everywhere at once.
    """
    value = VU[i, v] / V[i]
    delta = max(delta_abs[v], delta_rel * (upper[i, v] - lower[i, v])) + source_shift[v]
    return lower[i, v] - delta <= value <= upper[i, v] + delta


@nb.njit(cache=True, inline="always")
def fails_detectors(i, ppd, lowest, VU, V, x, lower, upper, delta_abs, delta_rel, source_shift, use_pad, use_nad,
                    eos_kind, eos):
    """Whether particle i's order can still drop (ppd > lowest) and its state fails a detector."""
    if ppd[i] <= lowest:
        return False
    if use_pad and admissibility(i, VU, V, x, eos_kind, eos) != PAD_OK:
        return True
    if use_nad:
        for v in range(VU.shape[1]):
            if not within_bounds(i, v, VU, V, lower, upper, delta_abs, delta_rel, source_shift):
                return True
    return False


@nb.njit(cache=True, parallel=True)
def detect(candidates, ppd, lowest, VU, V, x, lower, upper, delta_abs, delta_rel, source_shift, use_pad, use_nad,
           eos_kind, eos):
    """Indices among candidates that fails_detectors flags."""
    m = candidates.size
    # cleared in the loop, not by np.zeros (numerics/__init__.py): 0.75 of the kernel's former time at 10,000
    # particles, 0.61 at 2,500
    flag = np.empty(m, dtype=np.bool_)
    for a in nb.prange(m):
        flag[a] = fails_detectors(candidates[a], ppd, lowest, VU, V, x, lower, upper, delta_abs, delta_rel,
                                  source_shift, use_pad, use_nad, eos_kind, eos)
    return candidates[flag]


@nb.njit(cache=True)
def neighbourhood(particles, start, index, n):
    """The particles and all their neighbours, sorted, without repeats."""
    mark = np.zeros(n, dtype=np.bool_)
    for i in particles:
        mark[i] = True
        for k in range(start[i], start[i + 1]):
            j = index[k]
            if j < n:
                mark[j] = True
    return np.nonzero(mark)[0]


@nb.njit(cache=True, parallel=True)
def keep_unsmooth(flagged, VU, V, x, lower, upper, delta_abs, delta_rel, source_shift, curvature, start, index,
                  eos_kind, eos):
    """The flagged particles that are not smooth extrema (Diot, Clain & Loubere 2012, 'u2' relaxation).

    A particle that passes PAD and breaks the NAD bound of variable v is accepted when, in
    every direction, the candidate's second derivative of v keeps one sign over the particle
    and its neighbours with min |.| >= max |.| / 2: a smooth maximum or minimum moving, not
    a new oscillation. curvature[i, v, c] are the candidate's MLS second derivatives (1D: xx;
    2D: xx, yy in columns 0 and 2).
    """
    n_curv = start.size - 1
    keep = np.ones(flagged.size, dtype=np.bool_)
    nvar = VU.shape[1]
    n_dir = curvature.shape[2]
    for a in nb.prange(flagged.size):
        i = flagged[a]
        if admissibility(i, VU, V, x, eos_kind, eos) != PAD_OK:
            continue
        smooth = True
        for v in range(nvar):
            if within_bounds(i, v, VU, V, lower, upper, delta_abs, delta_rel, source_shift):
                continue
            for c in range(n_dir):
                if n_dir == 3 and c == 1:
                    continue  # the mixed derivative has no sign to keep
                lo = curvature[i, v, c]
                hi = curvature[i, v, c]
                small = abs(curvature[i, v, c])
                large = small
                for k in range(start[i], start[i + 1]):
                    j = index[k]
                    if j >= n_curv:
                        continue  # ghosts carry no candidate curvature
                    X = curvature[j, v, c]
                    lo = min(lo, X)
                    hi = max(hi, X)
                    small = min(small, abs(X))
                    large = max(large, abs(X))
                if not (lo * hi > 0.0 and small >= 0.5 * large):
                    smooth = False
                    break
            if not smooth:
                break
        keep[a] = not smooth
    return flagged[keep]
