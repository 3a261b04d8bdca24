"""Fast paths of the per-pair kernels for the Eulerian 2D Tait scenes (all the viscous cases).

The generic kernels (mls._apply, rates.pair_fluxes, rates.compute_rates, mood.local_bounds and detect) loop over the
dimension and the variables through small scratch arrays, which the compiler keeps in
memory. Here D = 2 and the primitives are (rho, u, v), so every state, slope and sum is a
scalar it keeps in registers: the same arithmetic in the same order, so the results are
bit-identical to the generic kernels' (tests/test_plane_tait.py), two to three times
faster. More savings need the fixed geometry: each pair is listed once with its normal and half
displacement (half_pairs) and solved once into its own flux row, which both particles read; the pairs of a
chunk of particles have their states expanded from each particle's row of Taylor data (TAYLOR_COLUMNS, which the
derivative pass also writes), then their Riemann solves run in one vectorised loop (pair_fluxes); the
per-entry weights 2 V_j |grad W_ij| and the zero-order sums are computed once (rate_weights); the derivative pass
visits only the neighbours within the MLS fit's support (fit_entries), the viscous Hessian's all of them; and the rates
pass also forms the viscous rows of the Hessian operator, from the velocity Hessian of the derivative pass, and
the stage's update of VU, and the NAD's bounds come with the stage's first detection (nad_check), so a stage
launches four parallel loops fewer (each launch wakes the sleeping OpenMP threads: numerics/__init__.py). The
loops index unsigned (_u), which spares every access numba's test for a negative index. Anything else (1D, the
stiffened gas, the Lagrangian frame, MOOD's recomputation of a few neighbourhoods) takes the generic kernels.
"""
import functools

import numba as nb
import numpy as np
from numba.core import config as numba_config

from .eos import tait_pressure_and_sound_speed, tait_water_pressure_and_sound_speed
from .flux import RUSANOV_LOW_MACH
from .mood import fails_detectors
from .viscous import hessian_force


def _compiled_with_slp(kernel):
    """kernel, compiled (when a call compiles it) with LLVM's SLP vectoriser, which numba leaves off by default
    since it miscompiled some code (numba PR 8852). It packs the derivative pass's 21 independent sums, the
    bounds' six minima and maxima and the rates' three sums into vector instructions without reordering any of
    them: the same bits, the derivatives in 0.7 of the time, the bounds in 0.88 and the rates in 0.93
    (Taylor-Green dx = 1/100 and the 100 x 100 cavity, two threads). test_plane_tait holds them to the generic
    kernels bit for bit."""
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
def derivatives(fit_start, fit_index, grad_w, hess_w, start, index, viscous_hess_w, prim, with_viscous, n_rows,
                taylor):
    """MLS gradients (n_rows x 3 x 2) and Hessians (n_rows x 3 x 3) of prim = (rho, u, v) at the N particles with
    a neighbour list, as mls.apply_operators (rows past N are left for the ghosts), over the entries fit_entries
    gives (as four arguments: as one tuple the pass took 1.6 times as long); with_viscous: also the velocity
    Hessians from viscous_hess_w (N x 2 x 3, as mls.hessians_at), over every entry of start and index (the viscous
    fit is the kernel's width). Also the fluid rows of taylor, the pair kernel's Taylor data (TAYLOR_COLUMNS), in the
    same pass."""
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
        _store_row(taylor, i, 0, f0, g00, g01, h00, h01, h02)
        _store_row(taylor, i, 1, f1, g10, g11, h10, h11, h12)
        _store_row(taylor, i, 2, f2, g20, g21, h20, h21, h22)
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
    the higher index), listed particle by particle: where each particle's pairs start (n + 1), each pair's second
    particle, its shape (n_x, n_y, d_x / 2, d_y / 2, r) in five rows of n_pairs, which the pair kernel reads as
    vectors, and per neighbour entry the pair whose flux that row reads; coincident particles read pair n_pairs,
    a row of zeros."""
    n = start.size - 1
    pair_start = np.zeros(n + 1, dtype=np.int64)
    for i in range(n):
        count = 0
        for k in range(start[i], start[i + 1]):
            if index[k] > i and dist[k] > 0.0:
                count += 1
        pair_start[i + 1] = pair_start[i] + count
    n_pairs = pair_start[n]
    # 32-bit like the neighbour index: 1.8 kB a particle at 46 neighbours, with the flux rows
    second = np.empty(n_pairs, dtype=np.int32)
    shape = np.empty((5, n_pairs))
    entry_pair = np.full(index.size, n_pairs, dtype=np.int32)
    p = 0
    for i in range(n):
        for k in range(start[i], start[i + 1]):
            r = dist[k]
            if index[k] > i and r > 0.0:
                second[p] = index[k]
                shape[0, p] = disp[k, 0] / r
                shape[1, p] = disp[k, 1] / r
                shape[2, p] = 0.5 * disp[k, 0]
                shape[3, p] = 0.5 * disp[k, 1]
                shape[4, p] = r
                entry_pair[k] = p
                p += 1
    for i in range(n):
        for k in range(start[i], start[i + 1]):
            if index[k] < i and dist[k] > 0.0:
                entry_pair[k] = entry_pair[mate[k]]
    return pair_start, second, shape, entry_pair


# the most pairs a chunk gathers, then solves, together (a chunk ends at a particle's last pair). Its buffers are
# allocated per chunk: 2048 (180 kB, in the L2 cache) took 0.96 of the pair kernel's time at 256 on Taylor-Green
# dx = 1/100 and the 100 x 100 cavity, in-process, as did 256 with the buffers allocated once per thread
PAIR_BLOCK = 2048
_STATE_ROWS = 8  # what _solve_block reads of a pair besides its shape: its two midpoint states, theta's floor, damping


@nb.njit(cache=True)
def pair_chunks(pair_start, limit):
    """The pair kernel's chunks of particles, as the first particle of each and an end: consecutive particles
    whose pairs number at most limit together (or a single particle with more)."""
    n = pair_start.size - 1
    bounds = [0]
    lo = 0
    for i in range(n):
        if i > lo and pair_start[i + 1] - pair_start[lo] > limit:
            bounds.append(i)
            lo = i
    bounds.append(n)
    return np.array(bounds, dtype=np.int64)


# The Taylor data a pair's states are expanded from, a row per particle: the value, the two first derivatives
# and the three second ones (xx, xy, yy) of rho, u and v, each term a group of four columns, the variables side by
# side and the fourth left zero, so that each term of the second particle's three expansions is one vector
# operation (_expand_row)
TAYLOR_COLUMNS = 24


@nb.njit(cache=True, inline="always")
def _store_row(taylor, i, v, value, gx, gy, hxx, hxy, hyy):
    """Primitive v of particle i with its gradient and Hessian into its Taylor row (_row_coefficients reads it)."""
    taylor[i, _u(v)] = value
    taylor[i, _u(4 + v)] = gx
    taylor[i, _u(8 + v)] = gy
    taylor[i, _u(12 + v)] = hxx
    taylor[i, _u(16 + v)] = hxy
    taylor[i, _u(20 + v)] = hyy


@nb.njit(cache=True)
def taylor_rows(prim, grad, hess, lo, taylor):
    """Rows lo on of the Taylor data (TAYLOR_COLUMNS) from prim, grad and hess; serial: the ghost rows, and the
    whole of an order-2 scene's, whose derivatives the fast derivative pass does not form (no Hessian then)."""
    with_hessian = hess.shape[2] > 0
    for i in range(lo, prim.shape[0]):
        for v in range(3):
            if with_hessian:
                _store_row(taylor, i, v, prim[i, v], grad[i, v, 0], grad[i, v, 1], hess[i, v, 0], hess[i, v, 1],
                           hess[i, v, 2])
            else:
                _store_row(taylor, i, v, prim[i, v], grad[i, v, 0], grad[i, v, 1], 0.0, 0.0, 0.0)


@nb.njit(cache=True, inline="always")
def _row_coefficients(taylor, i, v):
    """Primitive v of particle i with its gradient and Hessian, as _expand takes them, from its Taylor row."""
    return (taylor[i, _u(v)], taylor[i, _u(4 + v)], taylor[i, _u(8 + v)], taylor[i, _u(12 + v)],
            taylor[i, _u(16 + v)], taylor[i, _u(20 + v)])


@nb.njit(cache=True, inline="always")
def _expand_row(taylor, i, d0, d1, q0, q1, q2, order):
    """rho, u and v of particle i expanded to the displacement d, from its row of the Taylor data: the row is one
    base address with the 18 coefficients at fixed offsets, where prim, grad and hess took three."""
    r, r0, r1, r00, r01, r11 = _row_coefficients(taylor, i, 0)
    u, u0, u1, u00, u01, u11 = _row_coefficients(taylor, i, 1)
    v, v0, v1, v00, v01, v11 = _row_coefficients(taylor, i, 2)
    return (_expand(r, r0, r1, r00, r01, r11, d0, d1, q0, q1, q2, order),
            _expand(u, u0, u1, u00, u01, u11, d0, d1, q0, q1, q2, order),
            _expand(v, v0, v1, v00, v01, v11, d0, d1, q0, q1, q2, order))


@nb.njit(cache=True, inline="always")
def _half_step(shape, p):
    """Pair p's half displacement and its quadratic terms, as _expand takes them (d, q)."""
    d0 = shape[2, p]
    d1 = shape[3, p]
    return d0, d1, 0.5 * d0 * d0, d0 * d1, 0.5 * d1 * d1


@nb.njit(cache=True, inline="always")
def _gather_chunk(pair_start, second, shape, ppd, taylor, first, end, low_mach, top_order, mach_floor,
                  viscous_damping, n_fluid_u, third, states):
    """The midpoint states of the pairs of particles first..end into states (_STATE_ROWS x the chunk's pairs),
    for _solve_block. third: every particle is at order 3, a constant here (pair_fluxes calls this twice, with
    True and False), so its loops have no branch on the order. The first particle's side is expanded in a loop of
    its own over the particle's pairs, its Taylor data held in registers, which the compiler vectorises across
    the pairs; the second particle's data is gathered pair by pair."""
    lo = pair_start[first]
    for particle in range(first, end):
        i = _u(particle)
        r0, gr0, gr1, hr0, hr1, hr2 = _row_coefficients(taylor, i, 0)
        r1, gu0, gu1, hu0, hu1, hu2 = _row_coefficients(taylor, i, 1)
        r2, gv0, gv1, hv0, hv1, hv2 = _row_coefficients(taylor, i, 2)
        for pair in range(pair_start[i], pair_start[i + _u(1)]):
            p = _u(pair)
            b = _u(pair - lo)
            d0, d1, q0, q1, q2 = _half_step(shape, p)
            order = 3 if third else min(ppd[i], ppd[_u(second[p])])
            states[0, b] = _expand(r0, gr0, gr1, hr0, hr1, hr2, d0, d1, q0, q1, q2, order)
            states[1, b] = _expand(r1, gu0, gu1, hu0, hu1, hu2, d0, d1, q0, q1, q2, order)
            states[2, b] = _expand(r2, gv0, gv1, hv0, hv1, hv2, d0, d1, q0, q1, q2, order)
    for particle in range(first, end):
        i = _u(particle)
        for pair in range(pair_start[i], pair_start[i + _u(1)]):
            p = _u(pair)
            b = _u(pair - lo)
            j = _u(second[p])
            d0, d1, q0, q1, q2 = _half_step(shape, p)
            order = 3 if third else min(ppd[i], ppd[j])
            rho, u, v = _expand_row(taylor, j, -d0, -d1, q0, q1, q2, order)
            states[3, b] = rho
            states[4, b] = u
            states[5, b] = v
            # the low-Mach dissipation on pairs both of whose particles keep the top order; elsewhere theta = 1
            # and no damping, which is the full Rusanov speed (min(S, max|u.n| + max c) = S)
            reduced = low_mach and order >= top_order and order >= 3 and j < n_fluid_u
            states[6, b] = mach_floor if reduced else 1.0
            states[7, b] = viscous_damping if reduced else 0.0


@_compiled_with_slp
@nb.njit(cache=True, parallel=True)
def pair_fluxes(ppd, pairs, n_fluid, taylor, slip, physics, flux):
    """rates.pair_fluxes over the half_pairs list: G . n of each pair into flux[pair] (n_pairs + 1 x 3; the last
    row stays zero), the states expanded from taylor (TAYLOR_COLUMNS, every row filled); particles from n_fluid on
    are ghosts. pairs: half_pairs' first three, then pair_chunks'. Each chunk of particles gathers its pairs'
    midpoint states first (_gather_chunk), then solves them all in one loop the compiler vectorises
    (_solve_block). Against blocks of 256 pairs in list order, which expanded from prim, grad and hess and
    copied each pair's normal and distance into the block's buffer, this takes 0.82 to 0.88 of the time
    (Taylor-Green dx = 1/100, two threads, in-process); the chunks alone, or the Taylor rows alone, gained
    nothing."""
    pair_start, second, shape, chunks = pairs
    prim_slip, grad_slip, hess_slip = slip
    eos = physics[1]
    low_mach = physics[4] == RUSANOV_LOW_MACH
    mach_floor, top_order, viscous_damping = physics[5], physics[6], physics[7]
    n_fluid_u = _u(n_fluid)
    # serial loops, not np.min or np.max (numerics/__init__.py)
    all_third = True
    for i in range(ppd.size):
        if ppd[i] != 3:
            all_third = False
            break
    capacity = 1
    for c in range(chunks.size - 1):
        capacity = max(capacity, pair_start[chunks[c + 1]] - pair_start[chunks[c]])
    with_slip = prim_slip.shape[0] > 0
    water = eos[2] == 7.0
    scale = eos[0] * eos[1] * eos[1] / eos[2]
    for chunk in nb.prange(chunks.size - 1):
        first = chunks[chunk]
        end = chunks[chunk + 1]
        lo = pair_start[first]
        hi = pair_start[end]
        states = np.empty((_STATE_ROWS, capacity))
        solved = np.empty((3, capacity))
        if all_third:
            _gather_chunk(pair_start, second, shape, ppd, taylor, first, end, low_mach, top_order, mach_floor,
                          viscous_damping, n_fluid_u, True, states)
        else:
            _gather_chunk(pair_start, second, shape, ppd, taylor, first, end, low_mach, top_order, mach_floor,
                          viscous_damping, n_fluid_u, False, states)
        _solve_block(states, hi - lo, shape[0, lo:hi], shape[1, lo:hi], shape[4, lo:hi], eos, water, scale,
                     low_mach, solved)
        for pair in range(lo, hi):
            p = _u(pair)
            b = _u(pair - lo)
            flux[p, 0] = solved[0, b]
            flux[p, 1] = solved[1, b]
            flux[p, 2] = solved[2, b]
        if with_slip:
            for particle in range(first, end):
                i = _u(particle)
                for pair in range(pair_start[i], pair_start[i + _u(1)]):
                    p = _u(pair)
                    j = _u(second[p])
                    if j < n_fluid_u:
                        continue
                    b = _u(pair - lo)
                    d0, d1, q0, q1, q2 = _half_step(shape, p)
                    order = 3 if all_third else min(ppd[i], ppd[j])
                    g = j - n_fluid_u
                    rS = _taylor(prim_slip, grad_slip, hess_slip, g, 0, -d0, -d1, q0, q1, q2, order)
                    uS = _taylor(prim_slip, grad_slip, hess_slip, g, 1, -d0, -d1, q0, q1, q2, order)
                    vS = _taylor(prim_slip, grad_slip, hess_slip, g, 2, -d0, -d1, q0, q1, q2, order)
                    flux[p, 0] = _local_lax_friedrichs(states[0, b], states[1, b], states[2, b], rS, uS, vS,
                                                       shape[0, p], shape[1, p], eos, water, scale, False, 0.0,
                                                       0.0)[0]


@nb.njit(cache=True, error_model="numpy")
def _solve_block(states, count, normal_x, normal_y, distance, eos, water, scale, low_mach, solved):
    """The Riemann solves of a chunk's gathered midpoint states, the pairs' normals and distances read from their
    shape rows, in a loop the compiler vectorises (four pairs to an AVX2 instruction). That needs a loop without
    branches: water and low_mach are the same for every pair, so each of their four combinations gets its own
    copy of the loop, with the flags as constants; the EOS parameters are copied into a tuple (read from their
    array they might alias the stores); and the numpy error model drops the zero-division checks (a state's NaN
    still reaches the detectors). The results go to their own buffer: stored straight into the flux rows (three
    to a pair) the loop does not vectorise, and takes twice as long."""
    params = (eos[0], eos[1], eos[2], eos[3])
    if water:
        if low_mach:
            _solve_loop(states, count, normal_x, normal_y, distance, params, True, scale, True, solved)
        else:
            _solve_loop(states, count, normal_x, normal_y, distance, params, True, scale, False, solved)
    elif low_mach:
        _solve_loop(states, count, normal_x, normal_y, distance, params, False, scale, True, solved)
    else:
        _solve_loop(states, count, normal_x, normal_y, distance, params, False, scale, False, solved)


@nb.njit(cache=True, inline="always", error_model="numpy")
def _solve_loop(states, count, normal_x, normal_y, distance, params, water, scale, low_mach, solved):
    for b in range(count):
        rL, uL, vL = states[0, b], states[1, b], states[2, b]
        rR, uR, vR = states[3, b], states[4, b], states[5, b]
        damping = states[7, b]
        extra = damping / (0.5 * (rL + rR) * distance[b]) if damping > 0.0 else 0.0
        mass, mx, my = _local_lax_friedrichs(rL, uL, vL, rR, uR, vR, normal_x[b], normal_y[b], params, water,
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


@_compiled_with_slp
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
def nad_check(start, index, U, step_start, ppd, lowest, candidate, detectors, eos_kind, eos):
    """mood.local_bounds for U = (rho, rho u, rho v), the stage's input, merged with step_start's bounds (lower,
    upper; empty arrays for none) as integrate merges them, and in the same pass mood.detect over every particle
    of the stage's candidate (VU, V, x), with detectors = (delta_abs, delta_rel, source_shift, use_pad, use_nad):
    the bounds, and the particles flagged. One parallel loop where there were two: 0.89 of their time (Taylor-Green
    dx = 1/100, two threads). The input is admissible, finite (integrate checks every stage's output), so the
    merge's minima need no rule for NaN."""
    VU, V, x = candidate
    delta_abs, delta_rel, source_shift, use_pad, use_nad = detectors
    lower0, upper0 = step_start
    merge = lower0.shape[0] > 0
    n = start.size - 1
    lower = np.empty((n, 3))
    upper = np.empty((n, 3))
    flag = np.empty(n, dtype=np.bool_)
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
        if merge:
            lo0 = min(lo0, lower0[i, 0])
            lo1 = min(lo1, lower0[i, 1])
            lo2 = min(lo2, lower0[i, 2])
            hi0 = max(hi0, upper0[i, 0])
            hi1 = max(hi1, upper0[i, 1])
            hi2 = max(hi2, upper0[i, 2])
        lower[i, 0] = lo0
        lower[i, 1] = lo1
        lower[i, 2] = lo2
        upper[i, 0] = hi0
        upper[i, 1] = hi1
        upper[i, 2] = hi2
        flag[i] = fails_detectors(i, ppd, lowest, VU, V, x, lower, upper, delta_abs, delta_rel, source_shift, use_pad,
                                  use_nad, eos_kind, eos)
    return lower, upper, np.flatnonzero(flag)
