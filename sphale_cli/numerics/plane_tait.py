"""Fast paths of the per-pair kernels for the Eulerian 2D Tait scenes (all the viscous cases).

The generic kernels (mls._apply, rates.pair_fluxes, rates.compute_rates, mood.local_bounds) loop over the
dimension and the variables through small scratch arrays, which the compiler keeps in
memory. Here D = 2 and the primitives are (rho, u, v), so every state, slope and sum is a
scalar it keeps in registers: the same arithmetic in the same order, so the results are
bit-identical to the generic kernels' (tests/test_plane_tait.py), two to three times
faster. Two more savings need the fixed geometry: each pair's flux is written into both of its
entries, so the rates read every row in order instead of through the reverse entries, and the
per-entry weights 2 V_j |grad W_ij| and the zero-order sums are computed once (rate_weights).
Anything else (1D, the stiffened gas, the Lagrangian frame, MOOD's recomputation of a few
neighbourhoods) takes the generic kernels.
"""
import numba as nb
import numpy as np

from .eos import tait_pressure_and_sound_speed, tait_water_pressure_and_sound_speed
from .flux import RUSANOV_LOW_MACH


@nb.njit(cache=True, parallel=True)
def derivatives(start, index, grad_w, hess_w, viscous_hess_w, prim, with_viscous, n_rows):
    """MLS gradients (n_rows x 3 x 2) and Hessians (n_rows x 3 x 3) of prim = (rho, u, v) at the N particles with
    a neighbour list, as mls.apply_operators (rows past N are left for the ghosts); with_viscous: also the
    velocity Hessians from viscous_hess_w (N x 2 x 3, as mls.hessians_at), in the same pass over the
    neighbours."""
    n = start.size - 1
    grad = np.empty((n_rows, 3, 2))
    hess = np.empty((n_rows, 3, 3))
    velocity_hessian = np.empty((n if with_viscous else 0, 2, 3))
    for i in nb.prange(n):
        f0 = prim[i, 0]
        f1 = prim[i, 1]
        f2 = prim[i, 2]
        g00 = g01 = g10 = g11 = g20 = g21 = 0.0
        h00 = h01 = h02 = h10 = h11 = h12 = h20 = h21 = h22 = 0.0
        v10 = v11 = v12 = v20 = v21 = v22 = 0.0
        for k in range(start[i], start[i + 1]):
            j = index[k]
            d0 = prim[j, 0] - f0
            d1 = prim[j, 1] - f1
            d2 = prim[j, 2] - f2
            gx = grad_w[k, 0]
            gy = grad_w[k, 1]
            g00 += gx * d0
            g01 += gy * d0
            g10 += gx * d1
            g11 += gy * d1
            g20 += gx * d2
            g21 += gy * d2
            hxx = hess_w[k, 0]
            hxy = hess_w[k, 1]
            hyy = hess_w[k, 2]
            h00 += hxx * d0
            h01 += hxy * d0
            h02 += hyy * d0
            h10 += hxx * d1
            h11 += hxy * d1
            h12 += hyy * d1
            h20 += hxx * d2
            h21 += hxy * d2
            h22 += hyy * d2
            if with_viscous:
                wxx = viscous_hess_w[k, 0]
                wxy = viscous_hess_w[k, 1]
                wyy = viscous_hess_w[k, 2]
                v10 += wxx * d1
                v11 += wxy * d1
                v12 += wyy * d1
                v20 += wxx * d2
                v21 += wxy * d2
                v22 += wyy * d2
        grad[i, 0, 0] = g00
        grad[i, 0, 1] = g01
        grad[i, 1, 0] = g10
        grad[i, 1, 1] = g11
        grad[i, 2, 0] = g20
        grad[i, 2, 1] = g21
        hess[i, 0, 0] = h00
        hess[i, 0, 1] = h01
        hess[i, 0, 2] = h02
        hess[i, 1, 0] = h10
        hess[i, 1, 1] = h11
        hess[i, 1, 2] = h12
        hess[i, 2, 0] = h20
        hess[i, 2, 1] = h21
        hess[i, 2, 2] = h22
        if with_viscous:
            velocity_hessian[i, 0, 0] = v10
            velocity_hessian[i, 0, 1] = v11
            velocity_hessian[i, 0, 2] = v12
            velocity_hessian[i, 1, 0] = v20
            velocity_hessian[i, 1, 1] = v21
            velocity_hessian[i, 1, 2] = v22
    return grad, hess, velocity_hessian


@nb.njit(cache=True, inline="always")
def _taylor(prim, grad, hess, i, v, d0, d1, q0, q1, q2, order):
    value = prim[i, v]
    if order >= 2:
        value += grad[i, v, 0] * d0
        value += grad[i, v, 1] * d1
    if order >= 3:
        value += hess[i, v, 0] * q0
        value += hess[i, v, 1] * q1
        value += hess[i, v, 2] * q2
    return value


@nb.njit(cache=True, inline="always")
def _tait(rho, eos, water, scale):
    """eos.tait_pressure_and_sound_speed, with the water branch's rho0 c0^2 / gamma (scale) formed once per call
    of the kernel."""
    if water:
        return tait_water_pressure_and_sound_speed(rho, eos, scale)
    return tait_pressure_and_sound_speed(rho, eos)


@nb.njit(cache=True, inline="always")
def _local_lax_friedrichs(rL, uL, vL, rR, uR, vR, n0, n1, eos, water, scale, low_mach, mach_floor, extra_speed):
    """flux._local_lax_friedrichs at a resting frame (w . n = 0), Tait, D = 2; water, scale: see _tait."""
    pL, cL = _tait(rL, eos, water, scale)
    pR, cR = _tait(rR, eos, water, scale)
    unL = 0.0 + uL * n0 + vL * n1
    unR = 0.0 + uR * n0 + vR * n1
    speed = max(abs(unL) + cL, abs(unR) + cR)
    speed_u = speed
    if low_mach:
        u2L = 0.0 + uL * uL + vL * vL
        u2R = 0.0 + uR * uR + vR * vR
        theta = min(1.0, max(np.sqrt(max(u2L / (cL * cL), u2R / (cR * cR))), mach_floor))
        speed_u = min(speed, max(abs(unL), abs(unR)) + theta * max(cL, cR) + extra_speed)
    mass = 0.5 * (rL * unL + rR * unR) - 0.5 * speed * (rR - rL)
    momentum_x = (0.5 * ((rL * uL * unL + pL * n0) + (rR * uR * unR + pR * n0))
                  - 0.5 * speed_u * (rR * uR - rL * uL))
    momentum_y = (0.5 * ((rL * vL * unL + pL * n1) + (rR * vR * unR + pR * n1))
                  - 0.5 * speed_u * (rR * vR - rL * vL))
    return mass, momentum_x, momentum_y


@nb.njit(cache=True, parallel=True)
def pair_fluxes(ppd, geometry, fields, slopes, slip, physics, flux, mate):
    """rates.pair_fluxes: G . n of every fluid entry whose neighbour has the higher index, written also into
    its reverse entry mate[k] (the one writer of that row), so that rates reads each row's fluxes in order."""
    start, index, disp, dist = geometry[0], geometry[1], geometry[2], geometry[3]
    prim = fields[0]
    grad, hess = slopes
    prim_slip, grad_slip, hess_slip = slip
    eos = physics[1]
    flux_kind, mach_floor, top_order, viscous_damping = physics[4], physics[5], physics[6], physics[7]
    n_fluid = start.size - 1
    with_slip = prim_slip.shape[0] > 0
    water = eos[2] == 7.0
    scale = eos[0] * eos[1] * eos[1] / eos[2]
    for i in nb.prange(n_fluid):
        for k in range(start[i], start[i + 1]):
            j = np.int64(index[k])
            r = dist[k]
            if j <= i or r <= 0.0:
                continue
            n0 = disp[k, 0] / r
            n1 = disp[k, 1] / r
            d0 = 0.5 * disp[k, 0]
            d1 = 0.5 * disp[k, 1]
            q0 = 0.5 * d0 * d0
            q1 = d0 * d1
            q2 = 0.5 * d1 * d1
            order = min(ppd[i], ppd[j])
            rL = _taylor(prim, grad, hess, i, 0, d0, d1, q0, q1, q2, order)
            uL = _taylor(prim, grad, hess, i, 1, d0, d1, q0, q1, q2, order)
            vL = _taylor(prim, grad, hess, i, 2, d0, d1, q0, q1, q2, order)
            rR = _taylor(prim, grad, hess, j, 0, -d0, -d1, q0, q1, q2, order)
            uR = _taylor(prim, grad, hess, j, 1, -d0, -d1, q0, q1, q2, order)
            vR = _taylor(prim, grad, hess, j, 2, -d0, -d1, q0, q1, q2, order)
            if flux_kind == RUSANOV_LOW_MACH and order >= top_order and order >= 3 and j < n_fluid:
                extra = viscous_damping / (0.5 * (rL + rR) * r) if viscous_damping > 0.0 else 0.0
                mass, mx, my = _local_lax_friedrichs(rL, uL, vL, rR, uR, vR, n0, n1, eos, water, scale, True,
                                                     mach_floor, extra)
            else:
                mass, mx, my = _local_lax_friedrichs(rL, uL, vL, rR, uR, vR, n0, n1, eos, water, scale, False, 0.0, 0.0)
            if with_slip and j >= n_fluid:
                g = j - n_fluid
                rS = _taylor(prim_slip, grad_slip, hess_slip, g, 0, -d0, -d1, q0, q1, q2, order)
                uS = _taylor(prim_slip, grad_slip, hess_slip, g, 1, -d0, -d1, q0, q1, q2, order)
                vS = _taylor(prim_slip, grad_slip, hess_slip, g, 2, -d0, -d1, q0, q1, q2, order)
                mass = _local_lax_friedrichs(rL, uL, vL, rS, uS, vS, n0, n1, eos, water, scale, False, 0.0, 0.0)[0]
            flux[k, 0] = mass
            flux[k, 1] = mx
            flux[k, 2] = my
            reverse = mate[k]
            if reverse >= 0:
                flux[reverse, 0] = mass
                flux[reverse, 1] = mx
                flux[reverse, 2] = my


@nb.njit(cache=True, parallel=True)
def rate_weights(start, index, disp, dist, gradw, V):
    """What rates needs of the fixed (Eulerian) geometry: per entry the signed weight 2 V_j |grad W| sign(j - i)
    (0 for coincident particles), per particle the zero-order sum sum_j 2 V_j grad W_ij."""
    n = start.size - 1
    signed = np.zeros(index.size)
    zero_order = np.empty((n, 2))
    for i in nb.prange(n):
        zero_x = 0.0
        zero_y = 0.0
        for k in range(start[i], start[i + 1]):
            j = index[k]
            r = dist[k]
            if r <= 0.0:
                continue
            sign = 1.0 if i < j else -1.0
            weight = 2.0 * V[j] * gradw[k]
            signed[k] = weight * sign
            zero_x += weight * sign * (sign * disp[k, 0] / r)
            zero_y += weight * sign * (sign * disp[k, 1] / r)
        zero_order[i, 0] = zero_x
        zero_order[i, 1] = zero_y
    return signed, zero_order


@nb.njit(cache=True, parallel=True)
def rates(active, start, signed_weight, zero_order, fields, body_force, rates_out, flux):
    """rates.compute_rates with every pair solved ahead (pair_fluxes, both entries of each pair filled) in a
    fixed geometry (rate_weights): Eulerian, so dV and dx are zero."""
    prim, V, p = fields[0], fields[2], fields[3]
    dVU, dV, dx = rates_out
    has_force = body_force.size > 0
    for m in nb.prange(active.size):
        i = active[m]
        acc0 = 0.0
        acc1 = 0.0
        acc2 = 0.0
        for k in range(start[i], start[i + 1]):
            weight = signed_weight[k]
            acc0 += weight * flux[k, 0]
            acc1 += weight * flux[k, 1]
            acc2 += weight * flux[k, 2]
        zero_x = zero_order[i, 0]
        zero_y = zero_order[i, 1]
        rho = prim[i, 0]
        un_i = 0.0 + prim[i, 1] * zero_x + prim[i, 2] * zero_y
        dVU[i, 0] = -V[i] * (acc0 - rho * un_i)
        dVU[i, 1] = -V[i] * (acc1 - (rho * prim[i, 1] * un_i + p[i] * zero_x))
        dVU[i, 2] = -V[i] * (acc2 - (rho * prim[i, 2] * un_i + p[i] * zero_y))
        if has_force:
            dVU[i, 1] += V[i] * rho * body_force[0]
            dVU[i, 2] += V[i] * rho * body_force[1]
        dV[i] = 0.0
        dx[i, 0] = 0.0
        dx[i, 1] = 0.0


@nb.njit(cache=True, parallel=True)
def local_bounds(start, index, U):
    """mood.local_bounds for U = (rho, rho u, rho v): min and max over the particle and its neighbours."""
    n = start.size - 1
    lower = np.empty((n, 3))
    upper = np.empty((n, 3))
    for i in nb.prange(n):
        lo0 = hi0 = U[i, 0]
        lo1 = hi1 = U[i, 1]
        lo2 = hi2 = U[i, 2]
        for k in range(start[i], start[i + 1]):
            j = index[k]
            mass, momentum_x, momentum_y = U[j, 0], U[j, 1], U[j, 2]
            lo0 = min(lo0, mass)
            hi0 = max(hi0, mass)
            lo1 = min(lo1, momentum_x)
            hi1 = max(hi1, momentum_x)
            lo2 = min(lo2, momentum_y)
            hi2 = max(hi2, momentum_y)
        lower[i, 0] = lo0
        lower[i, 1] = lo1
        lower[i, 2] = lo2
        upper[i, 0] = hi0
        upper[i, 1] = hi1
        upper[i, 2] = hi2
    return lower, upper
