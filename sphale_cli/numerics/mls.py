"""Moving-least-squares derivative operators with a quadratic (or quartic) basis.

At particle i the field is fitted, in the weighted least-squares sense over i and its
neighbours, by a quadratic polynomial in s = (r - r_i)/h_i (1D: 3 terms, 2D: 6). Its
derivative coefficients at r_i are linear in the neighbour values, so they are stored
as per-neighbour weights: ``grad_i phi = sum_k G[k] (phi_j - phi_i)`` and likewise for
the Hessian (1D: [xx]; 2D: [xx, xy, yy]). Differences with phi_i are exact because the
fit reproduces constants. Weights depend on positions only: the Eulerian frame builds
them once.

The quartic basis (1D: 5 terms, 2D: 15) serves the Hessian viscous operator only: its
Hessian is exact on quartic fields, where the quadratic fit's is off by O(h^2) times the
fourth derivatives, which is what made the viscous dissipation of a Taylor-Green mode
1.6% too weak at dx = 1/50.
"""
import numba as nb
import numpy as np


@nb.njit(cache=True, inline="always")
def n_basis(dim, degree=2):
    if degree == 4:
        return 5 if dim == 1 else 15
    return 3 if dim == 1 else 6


@nb.njit(cache=True, inline="always")
def n_hessian(dim):
    return 1 if dim == 1 else 3


@nb.njit(cache=True)
def _basis(s, dim, out):
    out[0] = 1.0
    if dim == 1:
        out[1] = s[0]
        out[2] = 0.5 * s[0] * s[0]
    else:
        out[1] = s[0]
        out[2] = s[1]
        out[3] = 0.5 * s[0] * s[0]
        out[4] = s[0] * s[1]
        out[5] = 0.5 * s[1] * s[1]
    if out.size > n_basis(dim):  # quartic: the cubic and quartic monomials after the quadratic ones
        x = s[0]
        if dim == 1:
            out[3] = x * x * x
            out[4] = x * x * x * x
        else:
            y = s[1]
            m = 6
            for total in (3, 4):
                for py in range(total + 1):
                    out[m] = x ** (total - py) * y ** py
                    m += 1


@nb.njit(cache=True)
def _invert_spd(a, out):
    """Gauss-Jordan inverse with partial pivoting; False when the matrix is numerically singular."""
    n = a.shape[0]
    m = a.copy()
    for r in range(n):
        for c in range(n):
            out[r, c] = 1.0 if r == c else 0.0
    scale = 0.0
    for r in range(n):
        scale = max(scale, abs(m[r, r]))
    for col in range(n):
        piv = col
        for r in range(col + 1, n):
            if abs(m[r, col]) > abs(m[piv, col]):
                piv = r
        if abs(m[piv, col]) <= 1e-12 * scale:
            return False
        if piv != col:
            for c in range(n):
                m[col, c], m[piv, c] = m[piv, c], m[col, c]
                out[col, c], out[piv, c] = out[piv, c], out[col, c]
        inv = 1.0 / m[col, col]
        for c in range(n):
            m[col, c] *= inv
            out[col, c] *= inv
        for r in range(n):
            if r != col and m[r, col] != 0.0:
                f = m[r, col]
                for c in range(n):
                    m[r, c] -= f * m[col, c]
                    out[r, c] -= f * out[col, c]
    return True


@nb.njit(cache=True, parallel=True)
def build_operators(start, disp, weight, self_weight, h, degree=2):
    """Per-neighbour gradient (nnz x D) and Hessian (nnz x nH) weights of the degree-2 (or 4) fit;
    ok[i] False where the fit is singular."""
    n = start.size - 1
    dim = disp.shape[1]
    nb_ = n_basis(dim, degree)
    nh = n_hessian(dim)
    grad = np.zeros((disp.shape[0], dim))
    hess = np.zeros((disp.shape[0], nh))
    ok = np.ones(n, dtype=np.bool_)
    for i in nb.prange(n):
        moment = np.zeros((nb_, nb_))
        p = np.empty(nb_)
        s = np.empty(dim)
        moment[0, 0] = self_weight[i]  # the particle itself: basis (1, 0, ...)
        for k in range(start[i], start[i + 1]):
            for d in range(dim):
                s[d] = disp[k, d] / h[i]
            _basis(s, dim, p)
            for a in range(nb_):
                for b in range(nb_):
                    moment[a, b] += weight[k] * p[a] * p[b]
        inverse = np.empty((nb_, nb_))
        if not _invert_spd(moment, inverse):
            ok[i] = False
            continue
        hi = h[i]
        for k in range(start[i], start[i + 1]):
            for d in range(dim):
                s[d] = disp[k, d] / hi
            _basis(s, dim, p)
            for d in range(dim):
                acc = 0.0
                for b in range(nb_):
                    acc += inverse[1 + d, b] * p[b]
                grad[k, d] = acc * weight[k] / hi
            for c in range(nh):
                acc = 0.0
                for b in range(nb_):
                    acc += inverse[1 + dim + c, b] * p[b]
                hess[k, c] = acc * weight[k] / (hi * hi)
    return grad, hess, ok


@nb.njit(cache=True, parallel=True)
def _apply(rows, start, index, grad_w, hess_w, field, with_gradient, with_hessian, n_rows):
    m = field.shape[1]
    dim = grad_w.shape[1]
    nh = hess_w.shape[1]
    grad = np.zeros((n_rows, m, dim if with_gradient else 0))
    hess = np.zeros((n_rows, m, nh if with_hessian else 0))
    for r in nb.prange(rows.size):
        i = rows[r]
        for k in range(start[i], start[i + 1]):
            j = index[k]
            for v in range(m):
                diff = field[j, v] - field[i, v]
                if with_gradient:
                    for d in range(dim):
                        grad[i, v, d] += grad_w[k, d] * diff
                if with_hessian:
                    for c in range(nh):
                        hess[i, v, c] += hess_w[k, c] * diff
    return grad, hess


def apply_operators(start, index, grad_w, hess_w, field, with_hessian, n_rows=None):
    """Gradients (N x m x D) and Hessians (N x m x nH) of the m columns of field at the N particles with a
    neighbour list; n_rows > N leaves room (zeros) after them, for the ghosts' derivatives."""
    n = start.size - 1
    return _apply(np.arange(n), start, index, grad_w, hess_w, field, True, with_hessian,
                  n if n_rows is None else n_rows)


def hessians_at(rows, start, index, hess_w, field):
    """Hessians (N x m x nH) of the columns of field at the listed rows only (zero elsewhere): MOOD's
    smooth-extremum test needs them around the few flagged particles, not everywhere."""
    return _apply(np.asarray(rows, dtype=np.int64), start, index, hess_w[:, :0], hess_w, field, False, True,
                  start.size - 1)[1]
