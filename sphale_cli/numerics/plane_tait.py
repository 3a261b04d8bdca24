"""Fast paths of the per-pair kernels for the Eulerian 2D Tait scenes (all the viscous cases).

The generic kernels (mls._apply, rates.pair_fluxes, rates.compute_rates, mood.local_bounds) loop over the
dimension and the variables through small scratch arrays, which the compiler keeps in
memory. Here D = 2 and the primitives are (rho, u, v), so every state, slope and sum is a
scalar it keeps in registers: the same arithmetic in the same order, so the results are
bit-identical to the generic kernels' (tests/test_plane_tait.py), two to three times
faster. More savings need the fixed geometry: each pair is listed once with its normal and half
displacement (half_pairs) and solved once into its own flux row, which both particles read; the Riemann
solves of a block of pairs run in one vectorised loop after their states are gathered; the
per-entry weights 2 V_j |grad W_ij| and the zero-order sums are computed once (rate_weights); the derivative pass
visits only the neighbours within the MLS fit's support (fit_entries), the viscous Hessian's all of them; and the rates
pass also forms the viscous rows of the Hessian operator, from the velocity Hessian of the derivative pass, and
the stage's update of VU, so a stage launches three parallel loops fewer (each launch wakes the sleeping OpenMP
threads: numerics/__init__.py). The loops index unsigned (_u), which spares every access numba's test for a
negative index. Anything else (1D, the stiffened gas, the Lagrangian frame, MOOD's recomputation of a few
neighbourhoods) takes the generic kernels.
"""
import functools

import numba as nb
import numpy as np
from numba.core import config as numba_config

from .eos import tait_pressure_and_sound_speed, tait_water_pressure_and_sound_speed
from .flux import RUSANOV_LOW_MACH
from .viscous import hessian_force


def _compiled_with_slp(kernel):
    """kernel, compiled (when a call compiles it) with LLVM's SLP vectoriser, which numba leaves off by default
    since it miscompiled some code (numba PR 8852). It packs the derivative pass's 21 independent sums, and the
    bounds' six minima and maxima, into vector instructions without reordering any of them: the same bits, the
    derivatives in 0.7 of the time and the bounds in 0.88 (Taylor-Green dx = 1/100 and the 100 x 100 cavity,
    two threads). test_plane_tait holds both to the generic kernels bit for bit."""
    @functools.wraps(kernel)
    def call(*args):
        previous = numba_config.SLP_VECTORIZE
        numba_config.SLP_VECTORIZE = True
        try:
            return kernel(*args)
        finally:
            numba_config.SLP_VECTORIZE = previous
    return call


@nb.njit(cache=True, inline="always")
def _u(index):
    """index as an unsigned 64-bit integer. Numba tests every signed array index for a negative value to wrap
    around (numba PR 929 drops the test for unsigned ones), a compare and a select on each access that also
    keeps some loops from vectorising; these kernels index only from 0 up, so their loops index unsigned: the
    same bits, the pair kernel in 0.9 of the time, the derivative pass in 0.8, the rates in 0.7. Mixed with a
    signed integer an unsigned one turns float, so constants added to it are unsigned too (_u(1))."""
    return np.uint64(index)


@nb.njit(cache=True)
def fit_entries(start, index, grad_w, hess_w):
    """The neighbour entries whose MLS fit weights are not all zero, as (start, index, gradient weights, Hessian
    weights) of their own: a fit narrower than the kernel (scheme.mls_support under 2 beta) gives the entries past
    its support zero weights, which the derivative pass need not visit (Taylor-Green at beta = 2, support 3: 45% of
    them). Each particle's entries keep their order, so the sums are the same."""
    n = start.size - 1
    keep = np.empty(index.size, dtype=np.bool_)
    fit_start = np.zeros(n + 1, dtype=start.dtype)
    for i in range(n):
        count = 0
        for k in range(start[i], start[i + 1]):
            nonzero = False
            for c in range(grad_w.shape[1]):
                nonzero = nonzero or grad_w[k, c] != 0.0
            for c in range(hess_w.shape[1]):
                nonzero = nonzero or hess_w[k, c] != 0.0
            keep[k] = nonzero
            count += nonzero
        fit_start[i + 1] = fit_start[i] + count
    chosen = np.flatnonzero(keep)
    return fit_start, index[chosen], grad_w[chosen], hess_w[chosen]


@_compiled_with_slp
@nb.njit(cache=True, parallel=True)
def derivatives(fit_start, fit_index, grad_w, hess_w, start, index, viscous_hess_w, prim, with_viscous, n_rows):
    """MLS gradients (n_rows x 3 x 2) and Hessians (n_rows x 3 x 3) of prim = (rho, u, v) at the N particles with
    a neighbour list, as mls.apply_operators (rows past N are left for the ghosts), over the entries fit_entries
    gives (as four arguments: as one tuple the pass took 1.6 times as long); with_viscous: also the velocity
    Hessians from viscous_hess_w (N x 2 x 3, as mls.hessians_at), over every entry of start and index (the viscous
    fit is the kernel's width)."""
    n = start.size - 1
    grad = np.empty((n_rows, 3, 2))
    hess = np.empty((n_rows, 3, 3))
    velocity_hessian = np.empty((n if with_viscous else 0, 2, 3))
    for particle in nb.prange(n):
        i = _u(particle)
        f0 = prim[i, 0]
        f1 = prim[i, 1]
        f2 = prim[i, 2]
        g00 = g01 = g10 = g11 = g20 = g21 = 0.0
        h00 = h01 = h02 = h10 = h11 = h12 = h20 = h21 = h22 = 0.0
        for entry in range(fit_start[i], fit_start[i + _u(1)]):
            k = _u(entry)
            j = _u(fit_index[k])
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
        v10 = v11 = v12 = v20 = v21 = v22 = 0.0
        if with_viscous:
            for entry in range(start[i], start[i + _u(1)]):
                k = _u(entry)
                j = _u(index[k])
                d1 = prim[j, 1] - f1
                d2 = prim[j, 2] - f2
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
def _expand(value, g0, g1, h0, h1, h2, d0, d1, q0, q1, q2, order):
    """The Taylor expansion of one primitive to the given order: value, its gradient (g) and its Hessian (h,
    components xx, xy, yy) at the displacement d, with q = (d0^2 / 2, d0 d1, d1^2 / 2)."""
    if order >= 2:
        value += g0 * d0
        value += g1 * d1
    if order >= 3:
        value += h0 * q0
        value += h1 * q1
        value += h2 * q2
    return value


@nb.njit(cache=True, inline="always")
def _taylor(prim, grad, hess, i, v, d0, d1, q0, q1, q2, order):
    value, g0, g1, h0, h1, h2 = _coefficients(prim, grad, hess, i, v)
    return _expand(value, g0, g1, h0, h1, h2, d0, d1, q0, q1, q2, order)


@nb.njit(cache=True, inline="always")
def _coefficients(prim, grad, hess, i, v):
    """Primitive v of particle i with its gradient and Hessian, as _expand takes them."""
    return prim[i, v], grad[i, v, 0], grad[i, v, 1], hess[i, v, 0], hess[i, v, 1], hess[i, v, 2]


@nb.njit(cache=True, inline="always")
def _tait(rho, eos, water, scale):
    """eos.tait_pressure_and_sound_speed, with the water branch's rho0 c0^2 / gamma (scale) formed once per call
    of the kernel."""
    if water:
        return tait_water_pressure_and_sound_speed(rho, eos, scale)
    return tait_pressure_and_sound_speed(rho, eos)


@nb.njit(cache=True, inline="always")
def _local_lax_friedrichs(rL, uL, vL, rR, uR, vR, n0, n1, eos, water, scale, low_mach, mach_floor, extra_speed):
    """flux.local_lax_friedrichs at a resting frame (w . n = 0), Tait, D = 2; water, scale: see _tait."""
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


@nb.njit(cache=True)
def half_pairs(start, index, disp, dist, mate):
    """Each pair of the fixed geometry once, solved from its lower-index particle (a ghost neighbour always has
    the higher index): its two particles, its shape (n_x, n_y, d_x / 2, d_y / 2, r) in a row of its own (read
    together: 5 x n_pairs, five streams, took the pair kernel 1.2 times as long on Taylor-Green dx = 1/100), and
    per neighbour entry the pair whose flux that row reads; coincident particles read pair n_pairs, a row of
    zeros."""
    n = start.size - 1
    n_pairs = 0
    for i in range(n):
        for k in range(start[i], start[i + 1]):
            if index[k] > i and dist[k] > 0.0:
                n_pairs += 1
    # 32-bit like the neighbour index: 1.8 kB a particle at 46 neighbours, with the flux rows
    first = np.empty(n_pairs, dtype=np.int32)
    second = np.empty(n_pairs, dtype=np.int32)
    shape = np.empty((n_pairs, 5))
    entry_pair = np.full(index.size, n_pairs, dtype=np.int32)
    p = 0
    for i in range(n):
        for k in range(start[i], start[i + 1]):
            r = dist[k]
            if index[k] > i and r > 0.0:
                first[p] = i
                second[p] = index[k]
                shape[p, 0] = disp[k, 0] / r
                shape[p, 1] = disp[k, 1] / r
                shape[p, 2] = 0.5 * disp[k, 0]
                shape[p, 3] = 0.5 * disp[k, 1]
                shape[p, 4] = r
                entry_pair[k] = p
                p += 1
    for i in range(n):
        for k in range(start[i], start[i + 1]):
            if index[k] < i and dist[k] > 0.0:
                entry_pair[k] = entry_pair[mate[k]]
    return first, second, shape, entry_pair


PAIR_BLOCK = 256  # pairs gathered, then solved, together: the block's buffers stay in the L1 cache
_STATE_ROWS = 11  # what _solve_block reads of a pair: its two midpoint states, theta's floor, damping, n, r


@nb.njit(cache=True, inline="always")
def _pair_midpoint(first, second, shape, ppd, p):
    """Pair p's particles (unsigned: _u), its half displacement and quadratic terms (_taylor's d and q) and its
    order."""
    i = _u(first[p])
    j = _u(second[p])
    d0 = shape[p, 2]
    d1 = shape[p, 3]
    return i, j, d0, d1, 0.5 * d0 * d0, d0 * d1, 0.5 * d1 * d1, min(ppd[i], ppd[j])


@nb.njit(cache=True, inline="always")
def _gather_block(first, second, shape, ppd, prim, grad, hess, lo, hi, low_mach, top_order, mach_floor,
                  viscous_damping, n_fluid_u, third, states):
    """The midpoint states of pairs lo..hi into states (_STATE_ROWS x PAIR_BLOCK), for _solve_block. third: every
    particle is at order 3, a constant here (pair_fluxes calls this twice, with True and False), so its loop has
    no branch on the order: 0.89 of the pair kernel's time."""
    # the pairs of a particle follow each other (half_pairs lists them from their first particle), so its
    # Taylor data is read once into registers, and only the second particle's is gathered per pair
    current = _u(prim.shape[0])  # no particle
    r0 = r1 = r2 = 0.0
    gr0 = gr1 = gu0 = gu1 = gv0 = gv1 = 0.0
    hr0 = hr1 = hr2 = hu0 = hu1 = hu2 = hv0 = hv1 = hv2 = 0.0
    for pair in range(lo, hi):
        p = _u(pair)
        i, j, d0, d1, q0, q1, q2, order = _pair_midpoint(first, second, shape, ppd, p)
        if third:
            order = 3
        if i != current:
            current = i
            r0, gr0, gr1, hr0, hr1, hr2 = _coefficients(prim, grad, hess, i, 0)
            r1, gu0, gu1, hu0, hu1, hu2 = _coefficients(prim, grad, hess, i, 1)
            r2, gv0, gv1, hv0, hv1, hv2 = _coefficients(prim, grad, hess, i, 2)
        b = _u(pair - lo)
        states[0, b] = _expand(r0, gr0, gr1, hr0, hr1, hr2, d0, d1, q0, q1, q2, order)
        states[1, b] = _expand(r1, gu0, gu1, hu0, hu1, hu2, d0, d1, q0, q1, q2, order)
        states[2, b] = _expand(r2, gv0, gv1, hv0, hv1, hv2, d0, d1, q0, q1, q2, order)
        states[3, b] = _taylor(prim, grad, hess, j, 0, -d0, -d1, q0, q1, q2, order)
        states[4, b] = _taylor(prim, grad, hess, j, 1, -d0, -d1, q0, q1, q2, order)
        states[5, b] = _taylor(prim, grad, hess, j, 2, -d0, -d1, q0, q1, q2, order)
        # the low-Mach dissipation on pairs both of whose particles keep the top order; elsewhere theta = 1 and
        # no damping, which is the full Rusanov speed (min(S, max|u.n| + max c) = S)
        reduced = low_mach and order >= top_order and order >= 3 and j < n_fluid_u
        states[6, b] = mach_floor if reduced else 1.0
        states[7, b] = viscous_damping if reduced else 0.0
        states[8, b] = shape[p, 0]
        states[9, b] = shape[p, 1]
        states[10, b] = shape[p, 4]


@nb.njit(cache=True, parallel=True)
def pair_fluxes(ppd, pairs, n_fluid, fields, slopes, slip, physics, flux):
    """rates.pair_fluxes over the half_pairs list: G . n of each pair into flux[pair] (n_pairs + 1 x 3; the last
    row stays zero); particles from n_fluid on are ghosts. Each block of pairs gathers its midpoint states
    first (scalar: the loads are indirect), then solves them all in one loop the compiler vectorises
    (_solve_block)."""
    first, second, shape = pairs
    prim = fields[0]
    grad, hess = slopes
    prim_slip, grad_slip, hess_slip = slip
    eos = physics[1]
    low_mach = physics[4] == RUSANOV_LOW_MACH
    mach_floor, top_order, viscous_damping = physics[5], physics[6], physics[7]
    n_pairs = first.size
    n_fluid_u = _u(n_fluid)
    # a serial loop, not np.min (numerics/__init__.py)
    all_third = True
    for i in range(ppd.size):
        if ppd[i] != 3:
            all_third = False
            break
    with_slip = prim_slip.shape[0] > 0
    water = eos[2] == 7.0
    scale = eos[0] * eos[1] * eos[1] / eos[2]
    for block in nb.prange((n_pairs + PAIR_BLOCK - 1) // PAIR_BLOCK):
        lo = block * PAIR_BLOCK
        hi = min(n_pairs, lo + PAIR_BLOCK)
        states = np.empty((_STATE_ROWS, PAIR_BLOCK))
        solved = np.empty((3, PAIR_BLOCK))
        if all_third:
            _gather_block(first, second, shape, ppd, prim, grad, hess, lo, hi, low_mach, top_order, mach_floor,
                          viscous_damping, n_fluid_u, True, states)
        else:
            _gather_block(first, second, shape, ppd, prim, grad, hess, lo, hi, low_mach, top_order, mach_floor,
                          viscous_damping, n_fluid_u, False, states)
        _solve_block(states, hi - lo, eos, water, scale, low_mach, solved)
        for pair in range(lo, hi):
            p = _u(pair)
            b = _u(pair - lo)
            flux[p, 0] = solved[0, b]
            flux[p, 1] = solved[1, b]
            flux[p, 2] = solved[2, b]
            if with_slip and second[p] >= n_fluid:
                _, j, d0, d1, q0, q1, q2, order = _pair_midpoint(first, second, shape, ppd, p)
                g = j - n_fluid_u
                rS = _taylor(prim_slip, grad_slip, hess_slip, g, 0, -d0, -d1, q0, q1, q2, order)
                uS = _taylor(prim_slip, grad_slip, hess_slip, g, 1, -d0, -d1, q0, q1, q2, order)
                vS = _taylor(prim_slip, grad_slip, hess_slip, g, 2, -d0, -d1, q0, q1, q2, order)
                flux[p, 0] = _local_lax_friedrichs(states[0, b], states[1, b], states[2, b], rS, uS, vS,
                                                   shape[p, 0], shape[p, 1], eos, water, scale, False, 0.0, 0.0)[0]


@nb.njit(cache=True, error_model="numpy")
def _solve_block(states, count, eos, water, scale, low_mach, solved):
    """The Riemann solves of a block of gathered midpoint states, in a loop the compiler vectorises (four pairs to
    an AVX2 instruction). That needs a loop without branches: water and low_mach are the same for every pair, so
    each of their four combinations gets its own copy of the loop, with the flags as constants; the EOS
    parameters are copied into a tuple (read from their array they might alias the stores); and the numpy error
    model drops the zero-division checks (a state's NaN still reaches the detectors)."""
    params = (eos[0], eos[1], eos[2], eos[3])
    if water:
        if low_mach:
            _solve_loop(states, count, params, True, scale, True, solved)
        else:
            _solve_loop(states, count, params, True, scale, False, solved)
    elif low_mach:
        _solve_loop(states, count, params, False, scale, True, solved)
    else:
        _solve_loop(states, count, params, False, scale, False, solved)


@nb.njit(cache=True, inline="always", error_model="numpy")
def _solve_loop(states, count, params, water, scale, low_mach, solved):
    for b in range(count):
        rL, uL, vL = states[0, b], states[1, b], states[2, b]
        rR, uR, vR = states[3, b], states[4, b], states[5, b]
        damping = states[7, b]
        extra = damping / (0.5 * (rL + rR) * states[10, b]) if damping > 0.0 else 0.0
        mass, mx, my = _local_lax_friedrichs(rL, uL, vL, rR, uR, vR, states[8, b], states[9, b], params, water,
                                             scale, low_mach, states[6, b], extra)
        solved[0, b] = mass
        solved[1, b] = mx
        solved[2, b] = my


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
def rates(active, start, entry_pair, signed_weight, zero_order, fields, body_force, rates_out, flux, viscous,
          update):
    """rates.compute_rates with every pair solved ahead (pair_fluxes over half_pairs) in a fixed geometry
    (rate_weights): Eulerian, so dV and dx are zero. viscous = (velocity Hessian, mu, rows): with a velocity
    Hessian (the derivative pass's), also viscous.hessian_viscous_rates into rows and its addition to the rates,
    in the same pass; with an empty one, neither. update = (a0, a1, dt, VU0, VUk, VU_out): with a VU_out, also
    the stage's update of VU as integrate._combine forms it (for when nothing changes the rates after this
    pass), which saves that parallel loop; with an empty one, no update."""
    prim, V, p = fields[0], fields[2], fields[3]
    dVU, dV, dx = rates_out
    velocity_hessian, mu, viscous_rows = viscous
    a0, a1, dt, VU0, VUk, VU_out = update
    has_force = body_force.size > 0
    with_viscous = velocity_hessian.shape[0] > 0
    with_update = VU_out.shape[0] > 0
    for m in nb.prange(active.size):
        i = _u(active[m])
        acc0 = 0.0
        acc1 = 0.0
        acc2 = 0.0
        for entry in range(start[i], start[i + _u(1)]):
            k = _u(entry)
            weight = signed_weight[k]
            pair = _u(entry_pair[k])
            acc0 += weight * flux[pair, 0]
            acc1 += weight * flux[pair, 1]
            acc2 += weight * flux[pair, 2]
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
        if with_viscous:
            viscous_rows[i, 0] = 0.0
            viscous_rows[i, 1] = V[i] * hessian_force(velocity_hessian, i, 0, 2, mu)
            viscous_rows[i, 2] = V[i] * hessian_force(velocity_hessian, i, 1, 2, mu)
            dVU[i, 1] += viscous_rows[i, 1]
            dVU[i, 2] += viscous_rows[i, 2]
        dV[i] = 0.0
        dx[i, 0] = 0.0
        dx[i, 1] = 0.0
        if with_update:
            for v in range(3):
                VU_out[i, v] = a0 * VU0[i, v] + a1 * (VUk[i, v] + dt * dVU[i, v])


@_compiled_with_slp
@nb.njit(cache=True, parallel=True)
def local_bounds(start, index, U):
    """mood.local_bounds for U = (rho, rho u, rho v): min and max over the particle and its neighbours."""
    n = start.size - 1
    lower = np.empty((n, 3))
    upper = np.empty((n, 3))
    for particle in nb.prange(n):
        i = _u(particle)
        lo0 = hi0 = U[i, 0]
        lo1 = hi1 = U[i, 1]
        lo2 = hi2 = U[i, 2]
        for entry in range(start[i], start[i + _u(1)]):
            j = _u(index[_u(entry)])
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
