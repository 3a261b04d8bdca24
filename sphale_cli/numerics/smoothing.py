"""Implicit residual smoothing (Jameson & Baker 1983) over the particles' neighbourhoods, for steady states.

An explicit scheme's step is capped by its fastest, grid-scale modes, while the approach to a steady state is
set by the slowest, smooth ones. Replacing the rates R by the solution of

    (1 + eps) Rs_i - eps sum_j a_ij Rs_j = R_i,     a_ij = V_j / sum_k V_k over the fluid neighbours,

damps a mode of the rates by 1 / (1 + eps (1 - a(k))), a(k) the neighbour average's response: about 1 / (1 + eps)
at the grid scale, where the average is near zero, and near 1 for the smooth modes (1 - eps k^2 R^2 / 8 for a
top-hat of radius R). So the grid-scale modes allow a longer step while the slow ones relax nearly as before,
per unit of (no longer physical) time. Rs = 0 where R = 0: the steady state is the scheme's own.

The average is a top-hat over the kernel's support: measured on the lid-driven cavity, a kernel-weighted average
or the nearest shell of neighbours (the classical stencil) left wall modes unstable at steps the top-hat holds
(docs/schemes.md).

The system is solved approximately by a few Jacobi sweeps, each one neighbour sum per conservative variable;
their truncation is still a fixed, invertible linear map of R. The sweeps do not conserve sum_i V_i R_i, so each
variable's defect is added back as a uniform rate per unit volume: the total mass changes as the unsmoothed rates
change it (not at all in a closed box), and the steady state keeps the mass the run started with.
"""
import numba as nb
import numpy as np

EDGE = 1e-9  # a neighbour with W <= EDGE W(0) sits on the support's edge


@nb.njit(cache=True)
def smoothing_neighbours(start, index, kern, self_kern, V):
    """Row starts, fluid neighbours (int32) and per particle V_i / sum_j V_j over them: the top-hat's weights
    a_ij = V_j / sum_k V_k act on the extensive rates V_j R_j as that one factor per row. The top-hat spans the
    kernel's support less its round-off edge (W > 1e-9 W(0): whether a neighbour at the edge, where W vanishes,
    is listed depends on round-off). Ghost entries are left out, so a sweep reads fluid rows only."""
    n = start.size - 1
    listed = index[:start[n]] < n
    for i in range(n):
        for k in range(start[i], start[i + 1]):
            listed[k] = listed[k] and kern[k] > EDGE * self_kern[i]
    row = np.zeros(n + 1, dtype=np.int64)
    for i in range(n):
        row[i + 1] = row[i] + np.count_nonzero(listed[start[i]:start[i + 1]])
    fluid = np.empty(row[n], dtype=np.int32)
    ratio = np.zeros(n)
    for i in range(n):
        m = row[i]
        total = 0.0
        for k in range(start[i], start[i + 1]):
            if listed[k]:
                fluid[m] = index[k]
                total += V[index[k]]
                m += 1
        if total > 0.0:
            ratio[i] = V[i] / total
    return row, fluid, ratio


@nb.njit(cache=True, parallel=True)
def _sweep(row, fluid, ratio, eps, raw, current, out):
    """One Jacobi sweep on the extensive rates Q = V R: Q_i <- (Q_i + eps V_i / sum V_j sum_j Q_j) / (1 + eps)."""
    n, nvar = raw.shape
    scale = 1.0 / (1.0 + eps)
    for i in nb.prange(n):
        c = eps * ratio[i]
        if nvar == 3:  # the 2D Tait rows: three accumulators in registers
            s0 = 0.0
            s1 = 0.0
            s2 = 0.0
            for m in range(row[i], row[i + 1]):
                j = fluid[m]
                s0 += current[j, 0]
                s1 += current[j, 1]
                s2 += current[j, 2]
            out[i, 0] = scale * (raw[i, 0] + c * s0)
            out[i, 1] = scale * (raw[i, 1] + c * s1)
            out[i, 2] = scale * (raw[i, 2] + c * s2)
        else:
            for v in range(nvar):
                out[i, v] = 0.0
            for m in range(row[i], row[i + 1]):
                j = fluid[m]
                for v in range(nvar):
                    out[i, v] += current[j, v]
            for v in range(nvar):
                out[i, v] = scale * (raw[i, v] + c * out[i, v])


@nb.njit(cache=True)
def _restore_totals(V, raw, smoothed):
    """Add each column's defect sum_i (raw - smoothed) back as a uniform rate per unit volume (V_i times it)."""
    n, nvar = raw.shape
    volume = 0.0
    for i in range(n):
        volume += V[i]
    for v in range(nvar):
        defect = 0.0
        for i in range(n):
            defect += raw[i, v] - smoothed[i, v]
        shift = defect / volume
        for i in range(n):
            smoothed[i, v] += V[i] * shift


def smooth_rates(neighbours, V, eps: float, sweeps: int, dVU: np.ndarray, work: np.ndarray) -> None:
    """Replace the extensive rates dVU (one row per fluid particle) by the smoothed ones, in place; neighbours is
    smoothing_neighbours' result; work is a scratch array of three dVU-shaped slabs, of which work[0] keeps the raw
    rates afterwards (a MOOD recomputation replaces its rows there and smooths again)."""
    raw, spare, other = work[0], work[1], work[2]
    raw[:] = dVU
    current = raw  # the first sweep starts from Rs = R
    for _ in range(sweeps):
        _sweep(*neighbours, eps, raw, current, spare)
        current, spare = spare, (other if current is raw else current)
    _restore_totals(V, raw, current)
    dVU[:] = current
