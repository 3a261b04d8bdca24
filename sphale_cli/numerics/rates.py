"""SPH-ALE semi-discrete rates (paper eqs. 5-7) with per-pair reconstruction order.

For particle i and neighbour j the Riemann problem sits at the midpoint. The pair
flux is always evaluated with the lower-index particle as the left state, so both
partners compute bit-identical numbers and the pair exchange is exactly antisymmetric
(the scheme is conservative wherever the zero-order term sum_j V_j grad W_ij vanishes).
Rates are computed only for the particles listed in ``active``: MOOD recomputes the
neighbourhood of flagged particles, nothing else.

In the Eulerian frame a full evaluation solves each fluid-fluid Riemann problem once:
``pair_fluxes`` fills the entries whose neighbour has the higher index, and ``compute_rates``
reads the partner's entry through ``mate`` (the reverse entry of each pair,
pairs.reverse_entries, built with the fixed geometry). That halves the dominant cost and changes
no bit, because the lower-index convention made both sides' numbers identical anyway. The
Lagrangian frame, whose lists change every stage, and MOOD's recomputation of a few
neighbourhoods solve their pairs in place (an empty ``flux``).

Tuples group the arrays (structure of arrays):
  geometry = (start, index, disp, dist, kern, gradw, self_kern)
  fields   = (prim, U, V, p, c)             prim = (rho, u[, p]),  U = (rho, rho u[, rho E])
  slopes   = (grad, hess)                   MLS derivatives of prim
  slip     = (prim, grad, hess)             slip images of the wall ghosts (ghost rows only; empty
                                            without walls), read for the mass row of ghost pairs
  physics  = (eos_kind, eos, lagrangian, body_force, flux_kind, mach_floor, top_order, viscous_damping)
  rates    = (dVU, dV, dx)
  pairs    = (flux, mate)                   flux[k] = G . n of entry k, filled where index[k] > i (Eulerian);
                                            mate[k] the entry of i in the row of index[k] (-1 for ghosts)
"""
import numba as nb
import numpy as np

from .eos import STIFFENED
from .flux import RUSANOV_LOW_MACH, local_lax_friedrichs


@nb.njit(cache=True, inline="always")
def _reconstruct(prim, grad, hess, side, var, d, quad, dim, order):
    """Taylor value at the midpoint: prim + grad . d (order >= 2) + hess : quad (order 3), where quad holds
    the quadratic monomials of d with the Taylor factors (1/2 d_x^2, d_x d_y, 1/2 d_y^2; 1D: 1/2 d^2)."""
    value = prim[side, var]
    if order >= 2:
        for a in range(dim):
            value += grad[side, var, a] * d[a]
    if order >= 3:
        for c in range(quad.size):
            value += hess[side, var, c] * quad[c]
    return value


@nb.njit(cache=True, inline="always")
def _taylor_monomials(d, dim, quad):
    quad[0] = 0.5 * d[0] * d[0]
    if dim == 2:
        quad[1] = d[0] * d[1]
        quad[2] = 0.5 * d[1] * d[1]


@nb.njit(cache=True, inline="always")
def _frame_speed(qL, qR, n, dim, lagrangian):
    """w_ij . n: the mean of the two states' normal velocities in the Lagrangian frame, 0 in the Eulerian."""
    wn = 0.0
    if lagrangian:
        for a in range(dim):
            wn += 0.5 * (qL[1 + a] + qR[1 + a]) * n[a]
    return wn


@nb.njit(cache=True)
def _image_mass_flux(qL, qR, n, dim, eos_kind, eos, lagrangian, hL, hR, out):
    """The mass row of Rusanov's flux from qL to the slip image qR of a wall ghost (ghosts.py): exactly
    antisymmetric with the mirror pair, so no mass crosses a wall or a corner; the frame's velocity comes from the
    same two states, so that it mirrors with them. Not inlined, unlike the pair's own solve: numba inlines the
    solver at every call site, which is most of what the kernels that call it take to compile (compute_rates 23 to
    28 s cold against 40 to 44 with this one inlined too), and only wall-ghost pairs come here."""
    local_lax_friedrichs(qL, qR, n, _frame_speed(qL, qR, n, dim, lagrangian), dim, eos_kind, eos, hL, hR, out, False,
                         0.0, 0.0)
    return out[0]


@nb.njit(cache=True, inline="always")
def _pair_flux(i, k, fields, slopes, slip, geometry, physics, ppd, n_fluid, d, quad, n, qL, qR, hL, hR, g, g_slip):
    """G . n of the pair of entry k in the row of i, oriented from its lower to its higher index
    (n from lo to hi); returns w_ij . n."""
    start, index, disp, dist, kern, gradw, self_kern = geometry
    prim = fields[0]
    grad, hess = slopes
    prim_slip, grad_slip, hess_slip = slip
    eos_kind, eos, lagrangian, body_force, flux_kind, mach_floor, top_order, viscous_damping = physics
    dim = disp.shape[1]
    nprim = prim.shape[1]
    j = np.int64(index[k])
    r = dist[k]
    lo = min(np.int64(i), j)  # a prange index is unsigned: mixed with int32 it would type as a float
    hi = max(np.int64(i), j)
    sign = 1.0 if i < j else -1.0
    # n from lo to hi; disp[k] is r_j - r_i
    for a in range(dim):
        n[a] = sign * disp[k, a] / r
        d[a] = 0.5 * sign * disp[k, a]
    order = min(ppd[i], ppd[j])
    _taylor_monomials(d, dim, quad)  # even in d: the same for both sides
    for v in range(nprim):
        qL[v] = _reconstruct(prim, grad, hess, lo, v, d, quad, dim, order)
    for a in range(dim):
        d[a] = -d[a]
    for v in range(nprim):
        qR[v] = _reconstruct(prim, grad, hess, hi, v, d, quad, dim, order)
    wn = _frame_speed(qL, qR, n, dim, lagrangian)
    # the low-Mach flux (flux.local_lax_friedrichs) where MOOD keeps the top order: MOOD is the shock
    # sensor, so pairs that fell back keep the full dissipation (Rusanov's flux); so do
    # wall-ghost pairs, whose dissipation holds the no-slip condition (without it the
    # wall row slips by 7% of the peak speed in Poiseuille flow)
    low_mach = flux_kind == RUSANOV_LOW_MACH and order >= top_order and order >= 3 and j < n_fluid
    # viscous_damping = mu for the Hessian viscous operator: the momentum jump is also
    # dissipated at the grid's viscous speed nu / r (Nishikawa's alpha-damping of viscous
    # fluxes). The Hessian of a quartic fit barely sees a grid-scale wave, and with the
    # low-Mach flux alone one grew near the walls (Couette: 20% of the plate speed)
    extra = viscous_damping / (0.5 * (qL[0] + qR[0]) * r) if low_mach and viscous_damping > 0.0 else 0.0
    # one call site for both fluxes: numba inlines the solver at each, and that inlining is most of the compile
    # time of this kernel and of compute_rates (a call site fewer: about 0.8 of it, the same bits)
    local_lax_friedrichs(qL, qR, n, wn, dim, eos_kind, eos, hL, hR, g, low_mach, mach_floor, extra)
    if prim_slip.shape[0] > 0 and j >= n_fluid:
        for v in range(nprim):
            qR[v] = _reconstruct(prim_slip, grad_slip, hess_slip, j - n_fluid, v, d, quad, dim, order)
        g[0] = _image_mass_flux(qL, qR, n, dim, eos_kind, eos, lagrangian, hL, hR, g_slip)
    return wn


@nb.njit(cache=True, parallel=True)
def pair_fluxes(ppd, geometry, fields, slopes, slip, physics, flux):
    """flux[k] = G . n for every entry k of a fluid row i whose neighbour index[k] > i (ghosts included:
    their index follows the fluid's). Eulerian frame: the frame speed w . n is zero."""
    start, index, disp, dist = geometry[0], geometry[1], geometry[2], geometry[3]
    prim = fields[0]
    dim = disp.shape[1]
    nvar = fields[1].shape[1]
    nprim = prim.shape[1]
    n_fluid = start.size - 1
    for i in nb.prange(n_fluid):
        # the scratch rows are spelled out in both kernels: packed into a tuple from a helper, the pair loop
        # ran 2.5 times slower (measured on the 50 x 50 cavity)
        d = np.empty(dim)
        quad = np.empty(3 if dim == 2 else 1)
        n = np.empty(dim)
        qL = np.empty(nprim)
        qR = np.empty(nprim)
        g = np.empty(nvar)
        g_slip = np.empty(nvar)
        hL = np.empty(nvar)
        hR = np.empty(nvar)
        for k in range(start[i], start[i + 1]):
            if index[k] <= i or dist[k] <= 0.0:
                continue
            _pair_flux(i, k, fields, slopes, slip, geometry, physics, ppd, n_fluid, d, quad, n, qL, qR, hL, hR, g,
                       g_slip)
            for v in range(nvar):
                flux[k, v] = g[v]


@nb.njit(cache=True, parallel=True)
def compute_rates(active, ppd, geometry, fields, slopes, slip, physics, rates, pairs):
    start, index, disp, dist, kern, gradw, self_kern = geometry
    prim, U, V, p, c = fields
    eos_kind, eos, lagrangian, body_force, flux_kind, mach_floor, top_order, viscous_damping = physics
    dVU, dV, dx = rates
    flux, mate = pairs
    solved = flux.shape[0] > 0
    dim = disp.shape[1]
    nvar = U.shape[1]
    nprim = prim.shape[1]
    energy = eos_kind == STIFFENED
    has_force = body_force.size > 0
    n_fluid = start.size - 1
    for a_i in nb.prange(active.size):
        i = active[a_i]
        d = np.empty(dim)
        quad = np.empty(3 if dim == 2 else 1)
        n = np.empty(dim)
        qL = np.empty(nprim)
        qR = np.empty(nprim)
        g = np.empty(nvar)
        g_slip = np.empty(nvar)
        hL = np.empty(nvar)
        hR = np.empty(nvar)
        acc = np.zeros(nvar)         # sum_j 2 V_j |grad W| (G . n_ij)
        zero_order = np.zeros(dim)   # sum_j 2 V_j grad W_ij
        dvol = 0.0
        shepard_num = np.zeros(dim)
        shepard_den = V[i] * self_kern[i]
        for a in range(dim):
            shepard_num[a] = shepard_den * prim[i, 1 + a]
        for k in range(start[i], start[i + 1]):
            j = index[k]
            r = dist[k]
            if r <= 0.0:
                continue
            sign = 1.0 if i < j else -1.0
            if solved:
                entry = k if i < j else mate[k]
                for v in range(nvar):
                    g[v] = flux[entry, v]
                wn = 0.0  # pairs are solved ahead in the Eulerian frame only
                for a in range(dim):
                    n[a] = sign * disp[k, a] / r
            else:
                wn = _pair_flux(i, k, fields, slopes, slip, geometry, physics, ppd, n_fluid, d, quad, n, qL,
                                qR, hL, hR, g, g_slip)
            weight = 2.0 * V[j] * gradw[k]
            for v in range(nvar):
                acc[v] += weight * sign * g[v]
            for a in range(dim):
                zero_order[a] += weight * sign * n[a]
            if lagrangian:
                # (w_ij - w_i) . n_ij with n_ij = sign n
                wi_n = 0.0
                for a in range(dim):
                    wi_n += prim[i, 1 + a] * n[a]
                dvol += weight * sign * (wn - wi_n)
                wk = V[j] * kern[k]
                shepard_den += wk
                for a in range(dim):
                    shepard_num[a] += wk * prim[j, 1 + a]
        # zero-order consistency term H_i . sum_j 2 V_j grad W_ij
        rho = prim[i, 0]
        un_i = 0.0
        for a in range(dim):
            un_i += prim[i, 1 + a] * zero_order[a]
        rel = 0.0 if lagrangian else un_i
        h_i0 = rho * rel
        dVU[i, 0] = -V[i] * (acc[0] - h_i0)
        for a in range(dim):
            h_ia = rho * prim[i, 1 + a] * rel + p[i] * zero_order[a]
            dVU[i, 1 + a] = -V[i] * (acc[1 + a] - h_ia)
        if energy:
            h_ie = U[i, nvar - 1] * rel + p[i] * un_i
            dVU[i, nvar - 1] = -V[i] * (acc[nvar - 1] - h_ie)
        if has_force:
            for a in range(dim):
                dVU[i, 1 + a] += V[i] * rho * body_force[a]
                if energy:
                    dVU[i, nvar - 1] += V[i] * rho * body_force[a] * prim[i, 1 + a]
        if lagrangian:
            dV[i] = V[i] * dvol
            for a in range(dim):
                dx[i, a] = shepard_num[a] / shepard_den
        else:
            dV[i] = 0.0
            for a in range(dim):
                dx[i, a] = 0.0
