"""Viscous fluxes of the paper's eq. 9 from the MLS velocity gradients.

    d(V_i U_i)/dt += sum_j V_i V_j 2 (Fv_ij - Fv_i) . grad W_ij,   Fv_ij = (Fv_i + Fv_j)/2
                   = sum_j V_i V_j (Fv_j - Fv_i) . grad W_ij

with Fv = tau = mu (grad u + grad u^T) in the momentum rows and tau . u in the energy row
(stiffened gas only; no heat conduction). Independent of the reconstruction order, so it
is computed once per Runge-Kutta stage, never inside the MOOD loop, and never at all
in an inviscid scene.

Beside it, the Hessian operator: div tau = mu (lap u + grad div u) per particle, from the
Hessian of a quartic MLS fit (mls.py), in the energy row div(tau . u) = (div tau) . u +
tau : grad u. Exact on quartic velocity fields; fourth order on a uniform lattice, where
eq. 9 is second order (Taylor-Green mode at dx = 1/50: dissipation rate off by 1e-4
instead of 3.8%). It is not a pair exchange, so momentum is conserved only where the
weights are symmetric (a uniform periodic lattice); eq. 9 conserves it on any layout.
"""
import numba as nb
import numpy as np

from .mls import hessians_at


@nb.njit(cache=True, inline="always")
def _stress(grad, i, a, b, mu):
    return mu * (grad[i, 1 + a, b] + grad[i, 1 + b, a])


@nb.njit(cache=True, parallel=True)
def gradient_correction(start, index, disp, dist, gradw, V):
    """B_i^-1 with B_i = sum_j V_j grad W_ij (x) (r_j - r_i): the difference operator with
    B_i^-1 grad W_ij is exact on linear fields, on any layout (identity where B is singular)."""
    n = start.size - 1
    dim = disp.shape[1]
    out = np.zeros((n, dim, dim))
    for i in nb.prange(n):
        B = np.zeros((dim, dim))
        for k in range(start[i], start[i + 1]):
            r = dist[k]
            if r <= 0.0:
                continue
            w = V[index[k]] * gradw[k] / r
            for c in range(dim):
                for d in range(dim):
                    B[c, d] += w * disp[k, c] * disp[k, d]
        if dim == 1:
            out[i, 0, 0] = 1.0 / B[0, 0] if B[0, 0] > 0.0 else 1.0
        else:
            det = B[0, 0] * B[1, 1] - B[0, 1] * B[1, 0]
            if abs(det) > 1e-12 * (B[0, 0] * B[0, 0] + B[1, 1] * B[1, 1]):
                out[i, 0, 0] = B[1, 1] / det
                out[i, 1, 1] = B[0, 0] / det
                out[i, 0, 1] = -B[0, 1] / det
                out[i, 1, 0] = -B[1, 0] / det
            else:
                out[i, 0, 0] = 1.0
                out[i, 1, 1] = 1.0
    return out


@nb.njit(cache=True, parallel=True)
def viscous_rates(start, index, disp, dist, gradw, V, prim, grad, mu, energy, correction, out):
    """out[i] = viscous part of d(V U)_i/dt for the particles with a neighbour list.

    correction: per-particle B_i^-1 (gradient_correction) applied to grad W_ij, or an
    empty array for the paper's operator.
    """
    n = start.size - 1
    dim = disp.shape[1]
    corrected = correction.shape[0] > 0
    for i in nb.prange(n):
        acc = np.zeros(dim)
        acc_e = 0.0
        e = np.empty(dim)
        for k in range(start[i], start[i + 1]):
            j = index[k]
            r = dist[k]
            if r <= 0.0:
                continue
            w = V[j] * gradw[k] / r  # times e = V_j grad W_ij
            for b in range(dim):
                e[b] = disp[k, b]
            if corrected:
                for b in range(dim):
                    e[b] = 0.0
                    for c in range(dim):
                        e[b] += correction[i, b, c] * disp[k, c]
            for a in range(dim):
                for b in range(dim):
                    acc[a] += w * (_stress(grad, j, a, b, mu) - _stress(grad, i, a, b, mu)) * e[b]
            if energy:
                for b in range(dim):
                    work_j = 0.0
                    work_i = 0.0
                    for a in range(dim):
                        work_j += _stress(grad, j, a, b, mu) * prim[j, 1 + a]
                        work_i += _stress(grad, i, a, b, mu) * prim[i, 1 + a]
                    acc_e += w * (work_j - work_i) * e[b]
        out[i, 0] = 0.0
        for a in range(dim):
            out[i, 1 + a] = V[i] * acc[a]
        if energy:
            out[i, dim + 1] = V[i] * acc_e


PAPER = "paper"
CORRECTED = "corrected"
HESSIAN = "hessian"
OPERATORS = (PAPER, CORRECTED, HESSIAN)


@nb.njit(cache=True, inline="always")
def _hessian_column(a, b, dim):
    """The column of d_a d_b in a Hessian row (2D: xx, xy, yy, so d_a d_b sits at a + b)."""
    return a + b if dim > 1 else 0


@nb.njit(cache=True, inline="always")
def hessian_force(velocity_hessian, i, a, dim, mu):
    """(div tau_i)_a = mu (lap u_a + d_a div u) from particle i's velocity Hessian (as hessian_viscous_rates)."""
    force = 0.0
    for b in range(dim):
        force += velocity_hessian[i, a, _hessian_column(b, b, dim)]
        force += velocity_hessian[i, b, _hessian_column(a, b, dim)]
    return force * mu


@nb.njit(cache=True, parallel=True)
def hessian_viscous_rates(V, prim, grad, velocity_hessian, mu, energy, out):
    """out[i] = V_i (0, div tau_i[, div(tau . u)_i]) from the velocity gradient (grad of prim) and the
    velocity Hessian (columns u_0..u_{D-1}; 2D components xx, xy, yy, so d_a d_b sits at a + b)."""
    n = out.shape[0]
    dim = grad.shape[2]
    for i in nb.prange(n):
        power = 0.0
        for a in range(dim):
            force = hessian_force(velocity_hessian, i, a, dim, mu)
            out[i, 1 + a] = V[i] * force
            if energy:
                power += force * prim[i, 1 + a]
                for b in range(dim):
                    power += _stress(grad, i, a, b, mu) * grad[i, 1 + a, b]
        out[i, 0] = 0.0
        if energy:
            out[i, dim + 1] = V[i] * power


@nb.njit(cache=True, parallel=True)
def add_rows(active, target, rows):
    for m in nb.prange(active.size):
        i = active[m]
        for v in range(target.shape[1]):
            target[i, v] += rows[i, v]


# The most a particle's quartic fit may weigh its neighbours, as stress_divergence_norms measures it, in units of
# 1/h^2, before the operator takes the quadratic fit's Hessian there instead. A uniform lattice has 28.6 (beta = 2),
# 31.1 (1.5) and 23.7 (1.25); a disordered one 27 to 32 at its median and up to 36 at its 90th percentile (beta 1.5
# and 2); the one-sided fits at a free edge reach 350 to 65,000. Those make the operator stiffer than any step the
# h^2 bound allows: on a disc of 1,247 random particles its largest eigenvalue is 27.9 / h^2 at beta = 2 and 136 /
# h^2 at 1.5, and 11.7 and 11.9 / h^2 with the fits past this limit on the quadratic (14% of the particles), where
# ssprk3's step at the default viscous_cfl allows 20.1 / h^2 (benchmarks/viscous_operator_spectra.py; docs/schemes.md,
# "Ill-conditioned quartic fits").
QUARTIC_STIFFNESS_LIMIT = 40.0


@nb.njit(cache=True, inline="always")
def _coupling(hess_w, k, a, b, dim):
    """Entry k's weight on velocity component b in (div tau)_a / mu, term for term as hessian_force sums it."""
    weight = 0.0
    for c in range(dim):
        if b == a:
            weight += hess_w[k, _hessian_column(c, c, dim)]
        if b == c:
            weight += hess_w[k, _hessian_column(a, c, dim)]
    return weight


@nb.njit(cache=True, parallel=True)
def stress_divergence_norms(start, hess_w, dim):
    """Per particle, the largest absolute row sum of the Hessian viscous operator per unit kinematic viscosity that
    the weights hess_w give it: over the components a row couples, each neighbour's |weight| and the particle's own
    |sum of the weights| (the fit acts on differences with it). By Gershgorin's theorem no eigenvalue of the
    operator exceeds the largest of them."""
    n = start.size - 1
    out = np.zeros(n)
    for i in nb.prange(n):
        worst = 0.0
        for a in range(dim):
            row = 0.0
            for b in range(dim):
                magnitude = 0.0
                total = 0.0
                for k in range(start[i], start[i + 1]):
                    c = _coupling(hess_w, k, a, b, dim)
                    magnitude += abs(c)
                    total += c
                row += magnitude + abs(total)
            worst = max(worst, row)
        out[i] = worst
    return out


@nb.njit(cache=True, parallel=True)
def _stress_divergence(velocity_hessian, out):
    """out[i] = div tau_i / mu from the velocity Hessian, as hessian_viscous_rates forms it."""
    n, dim = out.shape
    for i in nb.prange(n):
        for a in range(dim):
            out[i, a] = hessian_force(velocity_hessian, i, a, dim, 1.0)


def viscous_spectral_radius(start, index, hess_w, ghost_source, ghost_sign, dim, iterations=100):
    """The largest magnitude of an eigenvalue of the Hessian viscous operator per unit kinematic viscosity (lap +
    grad div, 1 / length^2) on this layout and its walls: what bounds an explicit step of the viscous term. A wall
    ghost's velocity there is ghost_sign times its source's, the part of it that follows the fluid's. Power
    iteration from a fixed pseudo-random start, so the same layout always gives the same figure. It approaches the
    radius from below: on a periodic lattice (dx = 1/25 to 1/100, beta 1.5 and 2) 100 iterations come within 0.5%
    of the largest eigenvalue of the operator's Fourier symbol, 50 within 1%."""
    apply = hessian_operator(start, index, hess_w, ghost_source, ghost_sign, dim)
    return largest_eigenvalue_magnitude(apply, start.size - 1, dim, iterations)


def hessian_operator(start, index, hess_w, ghost_source, ghost_sign, dim):
    """The Hessian viscous operator per unit kinematic viscosity as a function of the fluid's velocity field
    (N x dim): div tau / mu at every particle, a wall ghost's velocity ghost_sign times its source's."""
    n = start.size - 1
    rows = np.arange(n)
    out = np.empty((n, dim))

    def apply(x):
        field = np.concatenate([x, ghost_sign[:, None] * x[ghost_source]])
        _stress_divergence(hessians_at(rows, start, index, hess_w, field), out)
        return out
    return apply


def largest_eigenvalue_magnitude(apply, n, dim, iterations):
    """Power iteration of the linear operator apply on (n x dim) fields, from a fixed pseudo-random start: |A x| with
    |x| = 1 after the iterations, which approaches the largest eigenvalue magnitude from below."""
    x = np.random.default_rng(0).standard_normal((n, dim))
    x /= np.sqrt(np.sum(x * x))
    radius = 0.0
    for _ in range(iterations):
        y = apply(x)
        radius = float(np.sqrt(np.sum(y * y)))
        if radius == 0.0:
            break
        x = y / radius
    return radius
