"""Cell-linked-list neighbour search with optional periodic directions.

The result is a compressed row list: the neighbours of particle i are
``index[start[i]:start[i+1]]`` with displacements ``disp[k] = r_j - r_i`` (minimum
image across periodic directions); i itself is not listed. A pair is kept when
``|r_j - r_i| < 2 h_ij``, ``h_ij = (h_i + h_j)/2``, the cubic spline's support.
Only the first ``n_query`` points get a list (ghost points are found, never queried).
A periodic length must be at least twice the largest support, so that a pair meets
through one image only.
"""
import numba as nb
import numpy as np

from .kernels import SUPPORT


@nb.njit(cache=True)
def _minimum_image(dx, period):
    if period > 0.0:
        dx -= period * np.round(dx / period)
    return dx


@nb.njit(cache=True)
def _grid(x, lower, period, cell):
    """Cells per direction and each point's flat cell index (non-periodic: grid starts at min x)."""
    n, dim = x.shape
    ncell = np.ones(2, dtype=np.int64)
    origin = np.zeros(2)
    for d in range(dim):
        if period[d] > 0.0:
            # fewer than 3 cells would visit a cell twice: then one cell spans the period
            ncell[d] = int(period[d] // cell)
            if ncell[d] < 3:
                ncell[d] = 1
            origin[d] = lower[d]
        else:
            origin[d] = x[:, d].min()
            ncell[d] = int((x[:, d].max() - origin[d]) // cell) + 1
    flat = np.empty(n, dtype=np.int64)
    for i in range(n):
        c = 0
        stride = 1
        for d in range(dim):
            if period[d] > 0.0:
                s = (x[i, d] - origin[d]) % period[d]
                ci = min(int(s * ncell[d] / period[d]), ncell[d] - 1)
            else:
                ci = min(int((x[i, d] - origin[d]) // cell), ncell[d] - 1)
            c += ci * stride
            stride *= ncell[d]
        flat[i] = c
    return ncell, flat


@nb.njit(cache=True)
def _bin(flat, ncells_total):
    counts = np.zeros(ncells_total + 1, dtype=np.int64)
    for c in flat:
        counts[c + 1] += 1
    cell_start = np.cumsum(counts)
    fill = cell_start[:-1].copy()
    members = np.empty(flat.size, dtype=np.int64)
    for i in range(flat.size):
        members[fill[flat[i]]] = i
        fill[flat[i]] += 1
    return cell_start, members


@nb.njit(cache=True)
def _visit(i, x, h, period, ncell, flat, cell_start, members, out_index, out_disp, offset):
    """Count (out_index is None-sized) or fill the neighbours of i; returns the count."""
    dim = x.shape[1]
    c = flat[i]
    cx = c % ncell[0]
    cy = c // ncell[0]
    found = 0
    ylo, yhi = (-1, 1) if dim == 2 else (0, 0)
    for oy in range(ylo, yhi + 1):
        ny = cy + oy
        if dim == 2:
            if period[1] > 0.0:
                if ncell[1] == 1 and oy != 0:
                    continue
                ny %= ncell[1]
            elif ny < 0 or ny >= ncell[1]:
                continue
        for ox in range(-1, 2):
            nx = cx + ox
            if period[0] > 0.0:
                if ncell[0] == 1 and ox != 0:
                    continue
                nx %= ncell[0]
            elif nx < 0 or nx >= ncell[0]:
                continue
            cj = nx + ny * ncell[0]
            for m in range(cell_start[cj], cell_start[cj + 1]):
                j = members[m]
                if j == i:
                    continue
                r2 = 0.0
                for d in range(dim):
                    dx = _minimum_image(x[j, d] - x[i, d], period[d])
                    r2 += dx * dx
                reach = SUPPORT * 0.5 * (h[i] + h[j])
                if r2 < reach * reach:
                    if out_index.size > 0:
                        out_index[offset + found] = j
                        for d in range(dim):
                            out_disp[offset + found, d] = _minimum_image(x[j, d] - x[i, d], period[d])
                    found += 1
    return found


@nb.njit(cache=True, parallel=True)
def find_neighbours(x, h, n_query, lower, period):
    """CSR neighbour lists (start, index, disp) of the first n_query points among all of x."""
    dim = x.shape[1]
    cell = SUPPORT * h.max()
    ncell, flat = _grid(x, lower, period, cell)
    cell_start, members = _bin(flat, ncell[0] * ncell[1])
    counts = np.zeros(n_query + 1, dtype=np.int64)
    no_index = np.empty(0, dtype=np.int32)
    no_disp = np.empty((0, dim))
    for i in nb.prange(n_query):
        counts[i + 1] = _visit(i, x, h, period, ncell, flat, cell_start, members, no_index, no_disp, 0)
    start = np.cumsum(counts)
    index = np.empty(start[-1], dtype=np.int32)
    disp = np.empty((start[-1], dim))
    for i in nb.prange(n_query):
        _visit(i, x, h, period, ncell, flat, cell_start, members, index, disp, start[i])
    return start, index, disp
