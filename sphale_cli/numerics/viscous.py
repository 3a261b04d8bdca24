"""Viscous fluxes of the paper's eq. 9 from the MLS velocity gradients.

    d(V_i U_i)/dt += sum_j V_i V_j 2 (Fv_ij - Fv_i) . grad W_ij,   Fv_ij = (Fv_i + Fv_j)/2
                   = sum_j V_i V_j (Fv_j - Fv_i) . grad W_ij

with Fv = tau = mu (grad u + grad u^T) in the momentum rows and tau . u in the energy row
(stiffened gas only; no heat conduction). Independent of the reconstruction order, so it
is computed once per Runge-Kutta stage, never inside the MOOD loop, and never at all
in an inviscid scene.
"""
import numba as nb
import numpy as np


@nb.njit(cache=True, inline="always")
def _stress(grad, i, a, b, mu):
    return mu * (grad[i, 1 + a, b] + grad[i, 1 + b, a])


@nb.njit(cache=True, parallel=True)
def viscous_rates(start, index, disp, dist, gradw, V, prim, grad, mu, energy, out):
    """out[i] = viscous part of d(V U)_i/dt for the particles with a neighbour list."""
    n = start.size - 1
    dim = disp.shape[1]
    for i in nb.prange(n):
        acc = np.zeros(dim)
        acc_e = 0.0
        for k in range(start[i], start[i + 1]):
            j = index[k]
            r = dist[k]
            if r <= 0.0:
                continue
            w = V[j] * gradw[k] / r  # times disp = V_j grad W_ij
            for a in range(dim):
                for b in range(dim):
                    acc[a] += w * (_stress(grad, j, a, b, mu) - _stress(grad, i, a, b, mu)) * disp[k, b]
            if energy:
                for b in range(dim):
                    work_j = 0.0
                    work_i = 0.0
                    for a in range(dim):
                        work_j += _stress(grad, j, a, b, mu) * prim[j, 1 + a]
                        work_i += _stress(grad, i, a, b, mu) * prim[i, 1 + a]
                    acc_e += w * (work_j - work_i) * disp[k, b]
        out[i, 0] = 0.0
        for a in range(dim):
            out[i, 1 + a] = V[i] * acc[a]
        if energy:
            out[i, dim + 1] = V[i] * acc_e


@nb.njit(cache=True, parallel=True)
def add_rows(active, target, rows):
    for m in nb.prange(active.size):
        i = active[m]
        for v in range(target.shape[1]):
            target[i, v] += rows[i, v]
