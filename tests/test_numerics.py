"""Unit tests of the numerics (sphale_cli.numerics), checked against mathematics and physics.

Every tolerance comes from the math being tested (quadrature or finite-difference error
bounds, round-off of a stated number of operations) or from the physics (conservation,
Galilean invariance of a uniform state), never from a replay of the code's own output.
"""

from __future__ import annotations

import math
import pathlib

import numpy as np
import pytest

from sphale_cli.assemble import assemble
from sphale_cli.case import case_from_toml
from sphale_cli.layouts import cartesian
from sphale_cli.numerics.eos import (STIFFENED, TAIT, stiffened_energy, stiffened_pressure,
                                     stiffened_sound_speed, tait_density, tait_pressure,
                                     tait_pressure_and_sound_speed, tait_sound_speed)
from sphale_cli.numerics.flux import local_lax_friedrichs
from sphale_cli.numerics.integrate import (SSPRK3, SSPRK43, Domain, Integrator, Mood, ParticleState, Physics,
                                          _stable_dt, closing_times)
from sphale_cli.numerics.kernels import kernel_derivative, kernel_value
from sphale_cli.numerics.mls import apply_operators, build_operators
from sphale_cli.numerics.mood import (PAD_DENSITY, PAD_NOT_FINITE, PAD_OK, PAD_PRESSURE,
                                      admissibility, detect, local_bounds)
from sphale_cli.numerics.neighbours import find_neighbours
from sphale_cli.numerics.pairs import pair_kernels
from sphale_cli.numerics.state import conservative_from_primitive, primitives

EPS = np.finfo(float).eps
CASES = pathlib.Path(__file__).resolve().parent.parent / "cases"

TAIT_WATER = np.array([1000.0, 1466.0, 7.0, 0.0])       # R1: rho0, c0, gamma, p0
TAIT_OFFSET = np.array([998.0, 80.0, 7.15, 1.0e5])      # a weakly compressible Tait with p0 != 0
TAMMANN_WATER = np.array([7.15, 3.0e8])                 # R2: gamma, pc
IDEAL_GAS = np.array([1.4, 0.0])                        # stiffened gas with pc = 0


# ------------------------------------------------------------------------------------
# helpers
# ------------------------------------------------------------------------------------
def lattice(dim: int, n: int, perturbation: float = 0.0, seed: int = 0):
    """n^dim particles, cell-centred on the unit box, optionally moved by U(-a, a) dx per axis."""
    x, V = cartesian([[0.0, 1.0]] * dim, [n] * dim)
    dx = 1.0 / n
    if perturbation:
        rng = np.random.default_rng(seed)
        x = x + perturbation * dx * rng.uniform(-1.0, 1.0, size=x.shape)
    return x, V, dx


def mls_derivatives(x, V, field, beta=2.0, period=(0.0, 0.0)):
    """Gradient and Hessian of one scalar field through the production pipeline."""
    dim = x.shape[1]
    h = beta * V ** (1.0 / dim)
    start, index, disp = find_neighbours(x, h, x.shape[0], np.zeros(2), np.asarray(period, float))
    dist, kern, gradw, self_kern = pair_kernels(start, index, disp, h)
    grad_w, hess_w, ok = build_operators(start, disp, kern, self_kern, h)
    grad, hess = apply_operators(start, index, grad_w, hess_w, np.ascontiguousarray(field[:, None]), True)
    return grad[:, 0, :], hess[:, 0, :], ok, (start, index)


def brute_force_neighbours(x, h, n_query, period):
    """{(i, j): r_j - r_i} over all pairs with |r_j - r_i| < 2 h_ij, minimum image across periods."""
    n, dim = x.shape
    pairs = {}
    for i in range(n_query):
        d = x - x[i]
        for a in range(dim):
            if period[a] > 0.0:
                d[:, a] -= period[a] * np.round(d[:, a] / period[a])
        reach = 2.0 * 0.5 * (h[i] + h)
        hit = (np.sum(d * d, axis=1) < reach * reach) & (np.arange(n) != i)
        for j in np.nonzero(hit)[0]:
            pairs[(i, int(j))] = d[j].copy()
    return pairs


def code_neighbours(x, h, n_query, lower, period):
    start, index, disp = find_neighbours(x, h, n_query, lower, period)
    assert start.size == n_query + 1, f"start has {start.size} entries, expected n_query + 1 = {n_query + 1}"
    pairs = {}
    for i in range(n_query):
        for k in range(start[i], start[i + 1]):
            key = (i, int(index[k]))
            assert key not in pairs, f"pair {key} listed twice"
            pairs[key] = disp[k].copy()
    return pairs


def assert_same_pairs(got, expected, label):
    missing = sorted(set(expected) - set(got))
    extra = sorted(set(got) - set(expected))
    assert not missing and not extra, (
        f"{label}: {len(got)} pairs found vs {len(expected)} by brute force; "
        f"missing {len(missing)} (first {missing[:5]}), extra {len(extra)} (first {extra[:5]})")
    worst = max((float(np.abs(got[k] - expected[k]).max()) for k in expected), default=0.0)
    # both sides compute x_j - x_i and one minimum-image shift: a few ulps of the coordinates
    scale = 8 * EPS * max(1.0, float(np.abs(list(expected.values())).max(initial=0.0)))
    assert worst <= scale, f"{label}: displacement differs by {worst:.3e} from brute force (allowed {scale:.1e})"


# ------------------------------------------------------------------------------------
# 1. kernel
# ------------------------------------------------------------------------------------
def _gauss_pieces(fun, breaks, npts=4):
    """Gauss-Legendre on every piece: exact for polynomials of degree <= 2 npts - 1 per piece."""
    nodes, weights = np.polynomial.legendre.leggauss(npts)
    total = 0.0
    for a, b in zip(breaks[:-1], breaks[1:]):
        t = 0.5 * (b - a) * nodes + 0.5 * (a + b)
        total += 0.5 * (b - a) * sum(w * fun(s) for w, s in zip(weights, t))
    return total


@pytest.mark.parametrize("h", [1.0e-3, 1.0, 7.3])
def test_kernel_normalised_1d(h):
    # W is a cubic on each of [-2h,-h], [-h,0], [0,h], [h,2h]: 4-point Gauss is exact there,
    # so the only error is round-off of ~16 terms
    total = _gauss_pieces(lambda s: kernel_value(abs(s), h, 1), [-2 * h, -h, 0.0, h, 2 * h])
    assert abs(total - 1.0) < 1e-13, f"1D: integral of W = {total!r}, expected 1"


@pytest.mark.parametrize("h", [1.0e-3, 1.0, 7.3])
def test_kernel_normalised_2d_radial(h):
    # integral over the plane = int_0^2h W(r) 2 pi r dr; r W(r) is a quartic on [0,h] and [h,2h]
    total = _gauss_pieces(lambda r: 2 * math.pi * r * kernel_value(r, h, 2), [0.0, h, 2 * h])
    assert abs(total - 1.0) < 1e-13, f"2D: integral of W = {total!r}, expected 1"


def test_kernel_normalised_2d_cartesian():
    # midpoint rule on a Cartesian grid (no use of radial symmetry). Error bound of the
    # product midpoint rule: |E| <= area * delta^2/24 * (max|W_xx| + max|W_yy|); for the
    # cubic spline |W_xx|, |W_yy| <= 3 sigma/h^4, area 16 h^2 -> |E| <= 4 sigma (delta/h)^2.
    h = 0.37
    m = 200
    delta = 4 * h / m
    c = -2 * h + (np.arange(m) + 0.5) * delta
    X, Y = np.meshgrid(c, c, indexing="ij")
    r = np.hypot(X, Y).ravel()
    total = sum(kernel_value(float(ri), h, 2) for ri in r) * delta * delta
    bound = 4 * (10 / (7 * math.pi)) * (delta / h) ** 2
    assert abs(total - 1.0) <= bound, f"2D grid: integral of W = {total!r}, expected 1 +- {bound:.1e}"


@pytest.mark.parametrize("dim", [1, 2])
def test_kernel_derivative_matches_finite_difference(dim):
    # central difference, step s = 1e-5 h: truncation <= s^2/6 max|W'''| = 4.5 sigma/h^4 s^2/6,
    # round-off ~ eps max|W|/s; both far below 1e-8 sigma/h^2 (the scale of W')
    rng = np.random.default_rng(11)
    for h in (0.02, 1.0, 3.0):
        sigma = (2 / 3) / h if dim == 1 else 10 / (7 * math.pi) / h ** 2
        s = 1e-5 * h
        qs = np.concatenate([rng.uniform(0.0, 2.0, 200), [0.25, 0.5, 1.5, 1.99]])
        qs = qs[(np.abs(qs - 1.0) > 1e-3) & (qs > 1e-3) & (qs < 2.0 - 1e-3)]  # away from the knots
        for q in qs:
            r = q * h
            fd = (kernel_value(r + s, h, dim) - kernel_value(r - s, h, dim)) / (2 * s)
            an = kernel_derivative(r, h, dim)
            assert abs(an - fd) <= 1e-8 * sigma / h, (
                f"dim {dim}, h {h}, q {q}: dW/dr = {an!r}, finite difference {fd!r}")
            assert an <= 0.0, f"dim {dim}, q {q}: dW/dr = {an} > 0 (W must decrease)"


@pytest.mark.parametrize("dim", [1, 2])
def test_kernel_compact_support_and_continuity(dim):
    h = 0.7
    for q in (2.0, 2.0 + 1e-12, 2.5, 10.0, 1e6):
        assert kernel_value(q * h, h, dim) == 0.0, f"W(q={q}) = {kernel_value(q * h, h, dim)}, expected 0"
        assert kernel_derivative(q * h, h, dim) == 0.0, f"dW/dr(q={q}) = {kernel_derivative(q * h, h, dim)}, expected 0"
    sigma = (2 / 3) / h if dim == 1 else 10 / (7 * math.pi) / h ** 2
    # both pieces agree at q = 1: W = sigma/4, dW/dr = -3/4 sigma/h, and (C^2) d2W/dr2 = 3/2 sigma/h^2
    e = 1e-9
    for fun, exact, slope in ((kernel_value, 0.25 * sigma, 0.75 * sigma / h),
                              (kernel_derivative, -0.75 * sigma / h, 1.5 * sigma / h ** 2)):
        left, right = fun(h * (1 - e), h, dim), fun(h * (1 + e), h, dim)
        # one-sided values differ from the limit by |slope| e h (plus round-off)
        tol = 2 * slope * e * h + 16 * EPS * abs(exact)
        assert abs(left - exact) <= tol and abs(right - exact) <= tol, (
            f"{fun.__name__} at q = 1 -/+: {left!r} / {right!r}, expected {exact!r} +- {tol:.1e}")
    # W and dW/dr tend to zero at the edge of the support
    # W ~ sigma/4 (2 - q)^3 and dW/dr ~ -3/4 sigma/h (2 - q)^2 as q -> 2
    w_edge, dw_edge = kernel_value(h * (2 - 1e-6), h, dim), kernel_derivative(h * (2 - 1e-6), h, dim)
    assert 0.0 <= w_edge <= 1e-18 * sigma, f"W(q = 2 - 1e-6) = {w_edge!r}, expected ~ 2.5e-19 sigma"
    assert abs(dw_edge) <= 1e-12 * sigma / h, f"dW/dr(q = 2 - 1e-6) = {dw_edge!r}, expected ~ -7.5e-13 sigma/h"
    # the value at the centre: sigma
    assert abs(kernel_value(0.0, h, dim) - sigma) <= 4 * EPS * sigma, f"W(0) = {kernel_value(0.0, h, dim)}, expected {sigma}"


# ------------------------------------------------------------------------------------
# 2. equations of state and conservative <-> primitive
# ------------------------------------------------------------------------------------
@pytest.mark.parametrize("eos", [TAIT_WATER, TAIT_OFFSET], ids=["p0=0", "p0=1e5"])
def test_tait_round_trip_and_sound_speed(eos):
    rho0 = eos[0]
    for rho in rho0 * np.array([0.9, 0.99, 1.0, 1.01, 1.1, 1.3]):
        p = tait_pressure(rho, eos)
        # the formula itself, written out here
        expected_p = rho0 * eos[1] ** 2 / eos[2] * ((rho / rho0) ** eos[2] - 1.0) + eos[3]
        assert abs(p - expected_p) <= 1e-12 * rho0 * eos[1] ** 2, f"p({rho}) = {p!r}, expected {expected_p!r}"
        back = tait_density(p, eos)
        # inverting x^gamma loses at most ~gamma ulps of rho (x^gamma ~ 1, conditioning 1/gamma)
        assert abs(back - rho) <= 64 * EPS * rho, f"tait_density(tait_pressure({rho!r})) = {back!r}"
        # c^2 = dp/drho: central difference, step 1e-4 rho; truncation ~ (1e-4)^2 * gamma^2 / 6 relative
        s = 1e-4 * rho
        dpdrho = (tait_pressure(rho + s, eos) - tait_pressure(rho - s, eos)) / (2 * s)
        c = tait_sound_speed(rho, eos)
        assert abs(c * c - dpdrho) <= 1e-7 * c * c, f"rho {rho}: c^2 = {c * c!r}, dp/drho = {dpdrho!r}"
    assert tait_sound_speed(rho0, eos) == pytest.approx(eos[1], rel=4 * EPS), "c(rho0) must be c0"
    assert tait_pressure(rho0, eos) == pytest.approx(eos[3], abs=1e-6), "p(rho0) must be p0"


@pytest.mark.parametrize("gamma", [2.0, 7.0, 7.15])
def test_tait_pressure_and_sound_speed_agree_with_separate_functions(gamma):
    """The fused (p, c) (integer gamma: repeated multiplication) equals the separate formulas.

    (rho/rho0)^gamma by up to 16 multiplications vs pow(): <= 16 ulps of the power, i.e. an
    absolute pressure error <= 16 eps rho0 c0^2/gamma (rho/rho0)^gamma; c relative <= 16 eps."""
    eos = np.array([1000.0, 1466.0, gamma, 2.5e4])
    for rho in (500.0, 950.0, 999.999, 1000.0, 1000.001, 1100.0, 2000.0):
        p, c = tait_pressure_and_sound_speed(rho, eos)
        p_ref, c_ref = tait_pressure(rho, eos), tait_sound_speed(rho, eos)
        k = eos[0] * eos[1] ** 2 / gamma
        tol_p = 16 * EPS * (k * (rho / eos[0]) ** gamma + abs(eos[3]))
        assert abs(p - p_ref) <= tol_p, f"gamma {gamma}, rho {rho}: fused p {p!r}, tait_pressure {p_ref!r}"
        assert abs(c - c_ref) <= 16 * EPS * c_ref, f"gamma {gamma}, rho {rho}: fused c {c!r}, tait_sound_speed {c_ref!r}"


@pytest.mark.parametrize("eos", [TAMMANN_WATER, IDEAL_GAS], ids=["tammann", "ideal"])
def test_stiffened_round_trip_and_sound_speed(eos):
    gamma, pc = eos
    for rho, p in [(1100.0, 5e9), (1000.0, 1e5), (1.2, 1e5), (1000.0, -0.5 * pc if pc else 3.0)]:
        e = stiffened_energy(rho, p, eos)
        p_back = stiffened_pressure(rho, e, eos)
        # p = (gamma-1) rho e - gamma pc: cancellation against gamma pc costs (gamma pc + |p|) ulps
        assert abs(p_back - p) <= 8 * EPS * (abs(p) + gamma * pc), f"p(rho, e(rho, {p!r})) = {p_back!r}"
        c = stiffened_sound_speed(rho, p, eos)
        expected = gamma * (p + pc) / rho
        assert abs(c * c - expected) <= 8 * EPS * expected, f"c^2 = {c * c!r}, gamma (p + pc)/rho = {expected!r}"
        # thermodynamics: c^2 = (dp/drho)_e + p/rho^2 (dp/de)_rho (isentropic derivative)
        sr, se = 1e-5 * rho, 1e-5 * e
        dp_drho = (stiffened_pressure(rho + sr, e, eos) - stiffened_pressure(rho - sr, e, eos)) / (2 * sr)
        dp_de = (stiffened_pressure(rho, e + se, eos) - stiffened_pressure(rho, e - se, eos)) / (2 * se)
        thermo = dp_drho + p / rho ** 2 * dp_de
        # p is linear in rho and in e: only round-off, ~ eps (gamma pc + |p|)/1e-5 relative to rho c^2
        assert abs(thermo - expected) <= 1e-9 * (expected + gamma * pc / rho), (
            f"(dp/drho)_s = {thermo!r}, gamma (p + pc)/rho = {expected!r}")
    if pc:
        assert math.isnan(stiffened_sound_speed(1000.0, -pc, eos)), "p + pc = 0 must give NaN sound speed"
        assert math.isnan(stiffened_sound_speed(1000.0, -2 * pc, eos)), "p + pc < 0 must give NaN sound speed"


@pytest.mark.parametrize("dim", [1, 2])
@pytest.mark.parametrize("kind", ["tait", "stiffened"])
def test_conservative_primitive_round_trip(kind, dim):
    rng = np.random.default_rng(5 + dim)
    n = 64
    velocity = rng.uniform(-300.0, 300.0, size=(n, dim))
    if kind == "tait":
        eos, eos_kind = TAIT_WATER, TAIT
        rho = rng.uniform(950.0, 1150.0, n)
        pressure = None
        expected_p = np.array([tait_pressure(r, eos) for r in rho])
    else:
        eos, eos_kind = TAMMANN_WATER, STIFFENED
        rho = rng.uniform(950.0, 1150.0, n)
        pressure = rng.uniform(-2.0e8, 6.0e9, n)  # includes p < 0 with p + pc > 0
        expected_p = pressure
    U = conservative_from_primitive(rho, velocity, pressure, eos_kind, eos)
    nvar_expected = 1 + dim + (1 if kind == "stiffened" else 0)
    assert U.shape == (n, nvar_expected), f"U has shape {U.shape}, expected {(n, nvar_expected)} (Tait: no energy)"
    # the conservative variables themselves, by hand
    np.testing.assert_allclose(U[:, 0], rho, rtol=0, atol=0)
    np.testing.assert_allclose(U[:, 1:1 + dim], rho[:, None] * velocity, rtol=2 * EPS)
    if kind == "stiffened":
        gamma, pc = eos
        rho_E = (pressure + gamma * pc) / (gamma - 1) + 0.5 * rho * (velocity ** 2).sum(axis=1)
        np.testing.assert_allclose(U[:, -1], rho_E, rtol=1e-14, err_msg="rho E")
    prim, p, c = primitives(U, eos_kind, eos)
    np.testing.assert_allclose(prim[:, 0], rho, rtol=0, atol=0, err_msg="rho")
    np.testing.assert_allclose(prim[:, 1:1 + dim], velocity, rtol=4 * EPS, atol=4 * EPS * 300, err_msg="velocity")
    if kind == "stiffened":
        gamma, pc = eos
        # p from rho E - rho u^2/2: cancellation costs ~ (rho E)(gamma - 1) ulps
        atol = 16 * EPS * (gamma - 1) * np.abs(U[:, -1])
        assert np.all(np.abs(p - expected_p) <= atol), f"pressure error {np.abs(p - expected_p).max():.3e} > {atol.max():.1e}"
        np.testing.assert_array_equal(prim[:, -1], p, err_msg="prim pressure column must equal p")
        c_expected = np.sqrt(gamma * (expected_p + pc) / rho)
    else:
        np.testing.assert_allclose(p, expected_p, rtol=1e-14, atol=1e-6, err_msg="Tait pressure")
        c_expected = eos[1] * (rho / eos[0]) ** (0.5 * (eos[2] - 1.0))
    np.testing.assert_allclose(c, c_expected, rtol=1e-12, err_msg="sound speed")


# ------------------------------------------------------------------------------------
# 3. neighbour search
# ------------------------------------------------------------------------------------
NEIGHBOUR_LAYOUTS = [
    (1, (0.0, 0.0)), (1, (1.0, 0.0)),
    (2, (0.0, 0.0)), (2, (1.0, 0.0)), (2, (0.0, 1.0)), (2, (1.0, 1.0)),
]


@pytest.mark.parametrize("dim,periodic", NEIGHBOUR_LAYOUTS,
                         ids=[f"{d}d-period{''.join('xy'[a] for a in range(2) if p[a]) or 'none'}"
                              for d, p in NEIGHBOUR_LAYOUTS])
@pytest.mark.parametrize("length", [1.0, 0.3])
def test_neighbours_equal_brute_force(dim, periodic, length):
    """Random points, variable h, points on and next to the periodic edges; >= 3 cells per period."""
    rng = np.random.default_rng(100 * dim + int(10 * length) + int(periodic[0]) + 2 * int(periodic[1]))
    n = 90 if dim == 1 else 400
    lower = np.array([-0.3, 0.2])
    period = np.array(periodic) * length
    x = lower[:dim] + rng.uniform(0.0, length, size=(n, dim))
    # points on and near the lower and upper periodic edges, in both directions
    edge = lower[0] + np.array([0.0, 1e-12, 1e-9 * length, length - 1e-9 * length, length * (1 - 1e-15)])
    x[:5, 0] = edge
    if dim == 2:
        x[5:10, 1] = lower[1] + np.array([0.0, 1e-12, 1e-9, length - 1e-9, length * (1 - 1e-15)])
        x[10:15, 0] = edge                                  # near the corners
        x[10:15, 1] = lower[1] + (edge[::-1] - lower[0])
    h = rng.uniform(0.010, 0.025, n) * length if dim == 1 else rng.uniform(0.02, 0.05, n) * length
    cells = [int(p // (2 * h.max())) for p in period if p > 0]
    assert all(c >= 3 for c in cells), f"set-up: {cells} cells per period"
    expected = brute_force_neighbours(x, h, n, period)
    got = code_neighbours(x, h, n, lower, period)
    assert len(expected) > 2 * n, f"set-up: only {len(expected)} pairs"
    assert_same_pairs(got, expected, f"dim {dim}, period {period}")
    # symmetry of the support test: (i, j) listed iff (j, i) listed, with opposite displacement
    for (i, j), d in got.items():
        assert (j, i) in got, f"pair ({i}, {j}) listed but not ({j}, {i})"
        assert np.array_equal(got[(j, i)], -d), f"disp({j},{i}) = {got[(j, i)]} is not -disp({i},{j}) = {-d}"


@pytest.mark.parametrize("dim", [1, 2])
def test_neighbours_partial_query(dim):
    """n_query < len(x): only the first points get lists, but they find every point (ghosts included)."""
    rng = np.random.default_rng(7 + dim)
    n = 120 if dim == 1 else 500
    x = rng.uniform(0.0, 1.0, size=(n, dim))
    h = rng.uniform(0.02, 0.05, n) if dim == 1 else rng.uniform(0.03, 0.06, n)
    n_query = n // 3
    period = np.array([1.0, 0.0])
    expected = brute_force_neighbours(x, h, n_query, period)
    got = code_neighbours(x, h, n_query, np.zeros(2), period)
    assert any(j >= n_query for (_, j) in expected), "set-up: no neighbour beyond n_query"
    assert_same_pairs(got, expected, f"dim {dim}, n_query {n_query} of {n}")


@pytest.mark.parametrize("case", ["random_1d_2cells", "random_1d_3cells", "random_2d_2x3cells",
                                  "lattice_strip_2d"])
def test_neighbours_short_period(case):
    """A period of 4-8 h_max (2 or 3 cells of 2 h_max): the minimum image is still unique
    (2 h_max <= period/2), and every pair must be found exactly once.

    Regression: the version first reviewed skipped the neighbouring cells whenever a periodic
    direction held fewer than 3 cells, so with exactly 2 cells it lost every pair across the
    cell boundary. The 2D strip is the paper's Couette set-up at a coarse resolution: periodic
    length 0.5, dx = 0.05, h = 2 dx.
    """
    rng = np.random.default_rng(3)
    if case.startswith("random_1d"):
        length = 0.12 if case == "random_1d_2cells" else 0.17
        x = rng.uniform(0.0, length, size=(80, 1))
        h = rng.uniform(0.010, 0.025, 80)
        h[0] = 0.025
        period = np.array([length, 0.0])
        cells = [2] if case == "random_1d_2cells" else [3]
    elif case == "random_2d_2x3cells":
        x = rng.uniform(0.0, 1.0, size=(300, 2)) * [0.12, 0.17]
        h = rng.uniform(0.010, 0.025, 300)
        h[0] = 0.025
        period = np.array([0.12, 0.17])
        cells = [2, 3]
    else:
        dx = 0.05
        x, _ = cartesian([[0.0, 0.5], [0.0, 1.0]], [10, 20])
        h = np.full(x.shape[0], 2 * dx)
        period = np.array([0.5, 0.0])
        cells = [2]
    assert [int(p // (2 * h.max())) for p in period if p > 0] == cells, "set-up: cells per period"
    assert 2 * h.max() <= 0.5 * period[period > 0].min(), "set-up: minimum image must be unique"
    expected = brute_force_neighbours(x, h, x.shape[0], period)
    got = code_neighbours(x, h, x.shape[0], np.zeros(2), period)   # also asserts no pair listed twice
    assert_same_pairs(got, expected, f"{case}, period {period}")


# ------------------------------------------------------------------------------------
# 4. MLS operators
# ------------------------------------------------------------------------------------
K = math.pi


def smooth_field(x):
    """f = sin(pi x) cos(pi y) + exp(x + y/2) (1D: sin(pi x) + exp(x)), its gradient and Hessian."""
    if x.shape[1] == 1:
        X = x[:, 0]
        f = np.sin(K * X) + np.exp(X)
        g = (K * np.cos(K * X) + np.exp(X))[:, None]
        H = (-K * K * np.sin(K * X) + np.exp(X))[:, None]
        return f, g, H
    X, Y = x[:, 0], x[:, 1]
    e = np.exp(X + 0.5 * Y)
    f = np.sin(K * X) * np.cos(K * Y) + e
    g = np.column_stack([K * np.cos(K * X) * np.cos(K * Y) + e, -K * np.sin(K * X) * np.sin(K * Y) + 0.5 * e])
    H = np.column_stack([-K * K * np.sin(K * X) * np.cos(K * Y) + e,
                         -K * K * np.cos(K * X) * np.sin(K * Y) + 0.5 * e,
                         -K * K * np.sin(K * X) * np.cos(K * Y) + 0.25 * e])
    return f, g, H


def observed_orders(dim, perturbation):
    """Orders of max and RMS gradient / Hessian errors over particles in [0.25, 0.75]^D (> 2 supports
    from the boundary at every resolution) from a log-log least-squares fit over three resolutions."""
    resolutions = (100, 200, 400) if dim == 1 else (20, 40, 80)
    errors = {k: [] for k in ("grad_max", "grad_rms", "hess_max", "hess_rms")}
    spacings = []
    for n in resolutions:
        x, V, dx = lattice(dim, n, perturbation, seed=1000 + n)
        f, g, H = smooth_field(x)
        grad, hess, ok, _ = mls_derivatives(x, V, f)
        inner = np.all((x > 0.25) & (x < 0.75), axis=1)
        assert ok[inner].all(), "MLS moment matrix singular at an interior particle"
        eg = np.abs(grad[inner] - g[inner]).max(axis=1)
        eh = np.abs(hess[inner] - H[inner]).max(axis=1)
        errors["grad_max"].append(eg.max())
        errors["grad_rms"].append(np.sqrt(np.mean(eg ** 2)))
        errors["hess_max"].append(eh.max())
        errors["hess_rms"].append(np.sqrt(np.mean(eh ** 2)))
        spacings.append(dx)
    orders = {k: float(np.polyfit(np.log(spacings), np.log(v), 1)[0]) for k, v in errors.items()}
    return orders, errors


# Gradient: the quadratic fit is exact for quadratics, error O(h^2). Hessian: O(h) in general
# (O(h^2) on a symmetric lattice). Random layouts make the worst-particle Hessian error an
# extreme-value statistic of the local configuration, so its order is judged on the RMS.
@pytest.mark.parametrize("dim", [1, 2])
@pytest.mark.parametrize("perturbation", [0.0, 0.25], ids=["uniform", "perturbed"])
def test_mls_convergence_orders(dim, perturbation):
    orders, errors = observed_orders(dim, perturbation)
    report = ", ".join(f"{k} {v:.2f}" for k, v in orders.items())
    assert orders["grad_max"] >= 1.8 and orders["grad_rms"] >= 1.8, (
        f"dim {dim}, perturbation {perturbation}: gradient order {report}, expected >= 2 (>= 1.8); "
        f"errors {errors['grad_max']}")
    assert orders["hess_rms"] >= 0.85, (
        f"dim {dim}, perturbation {perturbation}: Hessian RMS order {orders['hess_rms']:.2f}, expected >= 1 "
        f"(>= 0.85); errors {errors['hess_rms']}")
    if perturbation == 0.0:
        # symmetric stencils cancel the odd error terms: second order for both
        assert orders["hess_max"] >= 1.8, f"uniform dim {dim}: Hessian max order {orders['hess_max']:.2f}, expected 2"
    # and the errors are small at the finest resolution (relative to |f''| ~ pi^2)
    assert errors["grad_max"][-1] < 2e-2 * K and errors["hess_rms"][-1] < 0.1 * K * K, (
        f"finest errors too large: grad {errors['grad_max'][-1]:.2e}, Hessian RMS {errors['hess_rms'][-1]:.2e}")


@pytest.mark.parametrize("dim", [1, 2])
@pytest.mark.parametrize("perturbation", [0.0, 0.3], ids=["uniform", "perturbed"])
def test_mls_exact_on_quadratics(dim, perturbation):
    """A quadratic is reproduced by the quadratic fit: exact gradient and Hessian at every particle
    whose moment matrix is regular (boundary particles included), up to round-off ~ eps |f| / h^2 cond."""
    x, V, dx = lattice(dim, 60 if dim == 1 else 24, perturbation, seed=17)
    if dim == 1:
        X = x[:, 0]
        f = 1.5 + 2.0 * X - 3.0 * X ** 2
        g = (2.0 - 6.0 * X)[:, None]
        H = np.full((X.size, 1), -6.0)
    else:
        X, Y = x[:, 0], x[:, 1]
        f = 1.5 + 2.0 * X - 0.7 * Y - 3.0 * X ** 2 + 1.1 * X * Y + 2.5 * Y ** 2
        g = np.column_stack([2.0 - 6.0 * X + 1.1 * Y, -0.7 + 1.1 * X + 5.0 * Y])
        H = np.tile([-6.0, 1.1, 5.0], (X.size, 1))
    grad, hess, ok, _ = mls_derivatives(x, V, f)
    assert ok.all(), f"{np.count_nonzero(~ok)} particles with a singular moment matrix"
    eg = np.abs(grad - g).max() / np.abs(g).max()
    eh = np.abs(hess - H).max() / np.abs(H).max()
    assert eg < 1e-10, f"quadratic: gradient relative error {eg:.2e}, expected 0 (< 1e-10)"
    assert eh < 1e-10, f"quadratic: Hessian relative error {eh:.2e}, expected 0 (< 1e-10)"


def test_mls_periodic_lattice():
    """Periodic 2D lattice: every particle is interior; a periodic smooth field converges everywhere."""
    errs = []
    for n in (16, 32):
        x, V, dx = lattice(2, n)
        f = np.sin(2 * math.pi * x[:, 0]) * np.cos(2 * math.pi * x[:, 1])
        gx = 2 * math.pi * np.cos(2 * math.pi * x[:, 0]) * np.cos(2 * math.pi * x[:, 1])
        grad, _, ok, _ = mls_derivatives(x, V, f, period=(1.0, 1.0))
        errs.append(np.abs(grad[:, 0] - gx).max())
    order = math.log(errs[0] / errs[1]) / math.log(2)
    assert order >= 1.8, f"periodic gradient order {order:.2f} from errors {errs}, expected 2"


# ------------------------------------------------------------------------------------
# 5. Rusanov flux
# ------------------------------------------------------------------------------------
def normal_flux_by_hand(q, n, wn, kind, eos):
    """H(U, w).n = F(U).n - (w.n) U from the primitives (rho, u[, p]), written from the Euler equations."""
    dim = n.size
    rho = q[0]
    u = np.asarray(q[1:1 + dim])
    un = float(u @ n)
    if kind == TAIT:
        rho0, c0, gamma, p0 = eos
        p = rho0 * c0 ** 2 / gamma * ((rho / rho0) ** gamma - 1) + p0
        U = np.concatenate([[rho], rho * u])
        F = np.concatenate([[rho * un], rho * u * un + p * n])
    else:
        gamma, pc = eos
        p = q[dim + 1]
        rho_E = (p + gamma * pc) / (gamma - 1) + 0.5 * rho * float(u @ u)
        U = np.concatenate([[rho], rho * u, [rho_E]])
        F = np.concatenate([[rho * un], rho * u * un + p * n, [(rho_E + p) * un]])
    return F - wn * U, U, F


def call_rusanov(qL, qR, n, wn, kind, eos, low_mach=False, mach_floor=0.0):
    """flux.local_lax_friedrichs on plain sequences: Rusanov's flux, or with low_mach the low-Mach one."""
    nvar = len(qL)  # Tait: (rho, u) -> (rho, rho u); stiffened: (rho, u, p) -> (rho, rho u, rho E)
    out = np.empty(nvar)
    local_lax_friedrichs(np.asarray(qL, float), np.asarray(qR, float), np.asarray(n, float), float(wn), n.size, kind,
                         eos, np.empty(nvar), np.empty(nvar), out, low_mach, mach_floor, 0.0)
    return out


def flux_states(kind, dim, rng, count):
    for _ in range(count):
        rho = rng.uniform(900.0, 1200.0)
        u = rng.uniform(-400.0, 400.0, dim)
        if kind == TAIT:
            yield np.concatenate([[rho], u])
        else:
            yield np.concatenate([[rho], u, [rng.uniform(-1e8, 6e9)]])


def unit_normals(dim, rng, count):
    if dim == 1:
        return [np.array([1.0]), np.array([-1.0])]
    angles = np.concatenate([[0.0, 0.5 * math.pi, math.pi, 0.25 * math.pi], rng.uniform(0, 2 * math.pi, count)])
    return [np.array([math.cos(a), math.sin(a)]) for a in angles]


@pytest.mark.parametrize("dim", [1, 2])
@pytest.mark.parametrize("kind", [TAIT, STIFFENED], ids=["tait", "stiffened"])
def test_rusanov_consistency(kind, dim):
    """G(U, U, n) = H(U).n exactly (the dissipation vanishes for equal states)."""
    eos = TAIT_WATER if kind == TAIT else TAMMANN_WATER
    rng = np.random.default_rng(21 + dim + 2 * kind)
    for q in flux_states(kind, dim, rng, 6):
        for n in unit_normals(dim, rng, 3):
            for wn in (0.0, 37.5, -250.0, float(q[1:1 + dim] @ n)):
                got = call_rusanov(q, q, n, wn, kind, eos)
                expected, U, F = normal_flux_by_hand(q, n, wn, kind, eos)
                # scale of the terms that are summed: |F| + |wn U|
                scale = np.abs(F) + abs(wn) * np.abs(U) + np.abs(expected)
                err = np.abs(got - expected)
                assert np.all(err <= 64 * EPS * scale + 1e-300), (
                    f"q {q}, n {n}, wn {wn}: G(U,U) = {got}, H(U).n = {expected}, error {err}")


@pytest.mark.parametrize("dim", [1, 2])
@pytest.mark.parametrize("kind", [TAIT, STIFFENED], ids=["tait", "stiffened"])
def test_rusanov_antisymmetry_and_dissipation(kind, dim):
    """G(qL, qR, n, wn) = -G(qR, qL, -n, -wn), and G is the mean flux minus S/2 (U_R - U_L)."""
    eos = TAIT_WATER if kind == TAIT else TAMMANN_WATER
    rng = np.random.default_rng(31 + dim + 2 * kind)
    states = list(flux_states(kind, dim, rng, 8))
    for qL, qR in zip(states[::2], states[1::2]):
        for n in unit_normals(dim, rng, 2):
            for wn in (0.0, 120.0, -75.0):
                g = call_rusanov(qL, qR, n, wn, kind, eos)
                g_swapped = call_rusanov(qR, qL, -n, -wn, kind, eos)
                scale = np.abs(g) + 1.0
                assert np.all(np.abs(g + g_swapped) <= 4 * EPS * scale), (
                    f"G(qL,qR,n,wn) = {g}, -G(qR,qL,-n,-wn) = {-g_swapped}")
                # the definition, with an independent closure
                HL, UL, _ = normal_flux_by_hand(qL, n, wn, kind, eos)
                HR, UR, _ = normal_flux_by_hand(qR, n, wn, kind, eos)
                if kind == TAIT:
                    cL, cR = (eos[1] * (q[0] / eos[0]) ** ((eos[2] - 1) / 2) for q in (qL, qR))
                else:
                    cL, cR = (math.sqrt(eos[0] * (q[-1] + eos[1]) / q[0]) for q in (qL, qR))
                S = max(abs(qL[1:1 + dim] @ n - wn) + cL, abs(qR[1:1 + dim] @ n - wn) + cR)
                expected = 0.5 * (HL + HR) - 0.5 * S * (UR - UL)
                tol = 64 * EPS * (np.abs(HL) + np.abs(HR) + S * (np.abs(UL) + np.abs(UR)))
                assert np.all(np.abs(g - expected) <= tol), f"G = {g}, Rusanov by hand = {expected}"


# ------------------------------------------------------------------------------------
# 6. a uniform state stays uniform (assembled from case files)
# ------------------------------------------------------------------------------------
def uniform_case(eos: str, frame: str, order: int, dim: int):
    if eos == "tait":
        text = (CASES / "riemann_r1.toml").read_text()
        overrides = ["initial.right.density=1100.0"]
        bounds = "[[0.0, 0.1], [0.0, 0.05]]"
    else:  # R2's left state on both sides, with a uniform velocity
        text = (CASES / "riemann_r2.toml").read_text()
        overrides = ["initial.right.density=1100.0", "initial.right.pressure=5e9"]
        bounds = "[[0.0, 1.0], [0.0, 0.5]]"
    velocity = "[100.0]" if dim == 1 else "[100.0, -60.0]"
    overrides += [f"initial.left.velocity={velocity}", f"initial.right.velocity={velocity}",
                  f'frame.kind="{frame}"', f"scheme.order={order}"]
    if dim == 2:
        overrides += ["case.dimension=2", 'reference.kind="none"', f"particles.bounds={bounds}",
                      "particles.count=[20, 10]"]
    return case_from_toml(text, overrides)


UNIFORM_STEPS = 5


@pytest.mark.parametrize("dim", [1, 2])
@pytest.mark.parametrize("order", [1, 3])
@pytest.mark.parametrize("frame", ["eulerian", "lagrangian"])
@pytest.mark.parametrize("eos", ["tait", "tammann"])
def test_uniform_state_is_preserved(eos, frame, order, dim):
    """Galilean-moving uniform state: all fluxes balance the zero-order term H_i, interior and edges.

    Every step adds round-off of O(eps) relative per stage to rho, rho u, rho E; five steps with
    three stages stay below 1e-12 relative (>= 200x margin). Velocity: relative to |u|."""
    sim = assemble(uniform_case(eos, frame, order, dim))
    state = sim.initial
    f0 = sim.fields(state, np.zeros(state.V.size))
    u0 = f0["velocity"][0]
    t = 0.0
    for _ in range(UNIFORM_STEPS):
        dt = sim.integrator.stable_dt(state, 0.4, 0.125)
        state, report = sim.integrator.step(state, dt)
        t += dt
        assert report.fallbacks == 0, f"{report.fallbacks} MOOD fallbacks on a uniform state"
    f = sim.fields(state, report.order)
    label = f"{eos}/{frame}/order {order}/{dim}D"
    tol = 1e-12
    drho = np.abs(f["density"] / f0["density"] - 1).max()
    du = np.abs(f["velocity"] - u0).max() / np.abs(u0).max()
    dp = np.abs(f["pressure"] / f0["pressure"] - 1).max()
    assert drho <= tol, f"{label}: max relative density change {drho:.2e}, expected 0 (<= {tol})"
    assert du <= tol, f"{label}: max relative velocity change {du:.2e}, expected 0 (<= {tol})"
    assert dp <= tol, f"{label}: max relative pressure change {dp:.2e}, expected 0 (<= {tol})"
    if frame == "lagrangian":
        dV = np.abs(state.V / sim.initial.V - 1).max()
        assert dV <= tol, f"{label}: max relative volume change {dV:.2e}, expected 0"
        # particles are advected with u: x(t) = x0 + u t (rounding of x itself: ~ eps |x| per stage)
        drift = np.abs(state.x - sim.initial.x - u0 * t).max()
        allowed = tol * np.abs(u0).max() * t + 8 * 3 * UNIFORM_STEPS * EPS * np.abs(sim.initial.x).max()
        assert drift <= allowed, f"{label}: positions off x0 + u t by {drift:.2e} (allowed {allowed:.1e})"
    else:
        dx = np.abs(state.x - sim.initial.x).max()
        assert dx <= 3 * UNIFORM_STEPS * EPS * np.abs(sim.initial.x).max(), f"{label}: Eulerian particles moved by {dx:.2e}"


# ------------------------------------------------------------------------------------
# 7. MOOD detectors
# ------------------------------------------------------------------------------------
def chain_lists(n):
    """Every particle neighbours every other (a fully connected stencil of n particles)."""
    start = np.arange(n + 1, dtype=np.int64) * (n - 1)
    index = np.array([j for i in range(n) for j in range(n) if j != i], dtype=np.int32)
    return start, index


def run_detect(VU_candidate, V, U_rk, ppd, delta_abs, delta_rel, use_pad=True, use_nad=True,
               eos_kind=TAIT, eos=TAIT_WATER, lowest=1, candidates=None, start_index=None):
    n = V.size
    start, index = start_index if start_index is not None else chain_lists(n)
    lower, upper = local_bounds(start, index, U_rk)
    candidates = np.arange(n) if candidates is None else candidates
    x = np.zeros((n, 1))
    return set(int(i) for i in detect(candidates, np.asarray(ppd, np.int8), lowest, VU_candidate, V, x, lower,
                                      upper, np.asarray(delta_abs, float), float(delta_rel),
                                      np.zeros(VU_candidate.shape[1]), use_pad, use_nad, eos_kind, eos))


def test_local_bounds_against_numpy():
    rng = np.random.default_rng(41)
    x = rng.uniform(0, 1, size=(200, 2))
    h = np.full(200, 0.05)
    start, index, _ = find_neighbours(x, h, 200, np.zeros(2), np.zeros(2))
    U = rng.normal(size=(200, 3))
    lower, upper = local_bounds(start, index, U)
    for i in range(200):
        stencil = np.concatenate([[i], index[start[i]:start[i + 1]]])
        np.testing.assert_array_equal(lower[i], U[stencil].min(axis=0), err_msg=f"lower bound of particle {i}")
        np.testing.assert_array_equal(upper[i], U[stencil].max(axis=0), err_msg=f"upper bound of particle {i}")


def test_nad_delta_absolute_dominates():
    # U^RK density 1000, 1010, 1020 on one stencil: range 20; delta_rel 1e-3 -> 0.02; delta_abs 0.05 wins
    U_rk = np.array([[1000.0, 0.0], [1010.0, 5.0], [1020.0, 10.0]])
    V = np.full(3, 0.5)
    delta_abs, delta_rel = [0.05, 1e3], 1e-3
    cases = {1020.04: False, 1020.06: True, 999.96: False, 999.94: True, 1015.0: False}
    for value, flagged in cases.items():
        U = U_rk.copy()
        U[1, 0] = value
        got = run_detect(U * V[:, None], V, U_rk, [3, 3, 3], delta_abs, delta_rel)
        assert (1 in got) == flagged, (
            f"density {value} vs bounds [1000, 1020], delta = max(0.05, 1e-3*20) = 0.05: "
            f"flagged {1 in got}, expected {flagged}")
        assert got <= {1}, f"unchanged particles flagged: {got - {1}}"


def test_nad_delta_relative_dominates():
    # delta_abs tiny: delta = 1e-3 * (max - min) = 0.02 for density, 1e-3 * 10 = 0.01 for momentum
    U_rk = np.array([[1000.0, 0.0], [1010.0, 5.0], [1020.0, 10.0]])
    V = np.full(3, 2.0)
    delta_abs, delta_rel = [1e-6, 1e-6], 1e-3
    for var, value, flagged in [(0, 1020.018, False), (0, 1020.022, True), (0, 999.982, False),
                                (0, 999.978, True), (1, 10.009, False), (1, 10.011, True),
                                (1, -0.009, False), (1, -0.011, True)]:
        U = U_rk.copy()
        U[0, var] = value
        got = run_detect(U * V[:, None], V, U_rk, [3, 3, 3], delta_abs, delta_rel)
        assert (0 in got) == flagged, (
            f"variable {var} = {value}: delta = 1e-3 (max-min); flagged {0 in got}, expected {flagged}")


def test_detect_skips_particles_at_lowest_order():
    U_rk = np.array([[1000.0, 0.0], [1010.0, 5.0], [1020.0, 10.0]])
    V = np.ones(3)
    U = U_rk.copy()
    U[:, 0] = [5000.0, np.nan, -1.0]  # NAD and PAD failures everywhere
    got = run_detect(U * V[:, None], V, U_rk, [1, 1, 1], [1e-3, 1e-3], 1e-3)
    assert got == set(), f"particles at the lowest order returned: {got}"
    got = run_detect(U * V[:, None], V, U_rk, [3, 1, 3], [1e-3, 1e-3], 1e-3)
    assert got == {0, 2}, f"flagged {got}, expected {{0, 2}} (particle 1 is at the lowest order)"
    # with a cascade 3 -> 2 -> 1 and lowest = 2, a particle at order 2 is not returned either
    got = run_detect(U * V[:, None], V, U_rk, [2, 3, 3], [1e-3, 1e-3], 1e-3, lowest=2)
    assert got == {1, 2}, f"flagged {got}, expected {{1, 2}} with lowest order 2"


def test_detect_only_candidates():
    U_rk = np.array([[1000.0, 0.0], [1010.0, 5.0], [1020.0, 10.0]])
    V = np.ones(3)
    U = U_rk.copy()
    U[:, 0] = [5000.0, 5000.0, 5000.0]
    got = run_detect(U * V[:, None], V, U_rk, [3, 3, 3], [1e-3, 1e-3], 1e-3, candidates=np.array([2]))
    assert got == {2}, f"flagged {got}, expected only the candidate 2"


@pytest.mark.parametrize("lagrangian", [False, True])
def test_the_stable_step_is_the_smallest_particle_step_and_nan_if_any_is_nan(lagrangian):
    # the same IEEE operations in numpy, and a minimum is exact in any order: equal bit for bit
    NONE = np.zeros(0)  # no closing times: a fixed geometry's
    rng = np.random.default_rng(7)
    n = 5000
    h = rng.uniform(0.01, 0.02, n)
    c = rng.uniform(9.0, 11.0, n)
    prim = np.column_stack([rng.uniform(0.9, 1.1, n), rng.normal(0.0, 1.0, n), rng.normal(0.0, 1.0, n)])
    cfl, viscous_cfl, mu = 0.4, 0.125, 0.01
    speed = c if lagrangian else c + np.sqrt(prim[:, 1] * prim[:, 1] + prim[:, 2] * prim[:, 2])
    particle_steps = np.minimum(cfl * h / speed, viscous_cfl * h * h * prim[:, 0] / mu)
    assert _stable_dt(h, c, prim, 2, lagrangian, mu, cfl, viscous_cfl, 1.0, 0.0, NONE) == particle_steps.min()
    # the viscous operator's own bound, operator_step rho / mu, where it is the shorter
    operator_step = 0.1 * viscous_cfl * 0.01 ** 2
    bounded = np.minimum(particle_steps, operator_step * prim[:, 0] / mu).min()
    assert bounded < particle_steps.min()
    assert _stable_dt(h, c, prim, 2, lagrangian, mu, cfl, viscous_cfl, 1.0, operator_step, NONE) == bounded
    # a NaN sound speed must reach the driver's check of the step, not vanish in the minimum
    c[1234] = np.nan
    assert np.isnan(_stable_dt(h, c, prim, 2, lagrangian, mu, cfl, viscous_cfl, 1.0, 0.0, NONE))


def test_closing_times_are_the_time_to_meet_at_the_velocity_difference():
    # four particles on a line, 1 cm apart; neighbour entries by hand (disp = r_j - r_i), particle 3 a ghost
    x = np.array([0.0, 0.01, 0.02, 0.03])
    u = np.array([30.0, -10.0, -10.0, 500.0])
    pairs = [(0, 1), (1, 0), (1, 2), (1, 3), (2, 1), (2, 3)]
    start = np.array([0, 1, 4, 6])
    index = np.array([j for _, j in pairs])
    disp = np.array([[x[j] - x[i]] for i, j in pairs])
    prim = np.column_stack([np.ones(4), u])
    got = closing_times(start, index, disp, np.abs(disp[:, 0]), prim, 3)
    # 0 and 1 close at 40 m/s over 1 cm; 1 and 2 move together; the ghost (index 3) closing fast on 1 and 2 is
    # left out
    assert got[0] == pytest.approx(0.01 / 40.0, rel=1e-14)
    assert got[1] == pytest.approx(0.01 / 40.0, rel=1e-14)
    assert got[2] == np.inf
    # in 2D only the component along the line between the two closes: a crossing motion does not
    disp2 = np.array([[0.01, 0.0], [-0.01, 0.0]])
    prim2 = np.array([[1.0, 5.0, 80.0], [1.0, -5.0, -80.0]])
    got2 = closing_times(np.array([0, 1, 2]), np.array([1, 0]), disp2, np.full(2, 0.01), prim2, 2)
    np.testing.assert_allclose(got2, 0.01 / 10.0, rtol=1e-14)


def test_a_moving_geometry_holds_the_step_under_the_closing_time():
    rng = np.random.default_rng(3)
    n = 200
    h = np.full(n, 0.02)
    c = np.full(n, 1.0)
    prim = np.column_stack([np.ones(n), rng.normal(size=n), rng.normal(size=n)])
    closing = rng.uniform(0.001, 1.0, n)
    acoustic = _stable_dt(h, c, prim, 2, True, 0.0, 0.4, 0.125, 1.0, 0.0, np.zeros(0))
    assert acoustic == pytest.approx(0.4 * 0.02)
    bounded = _stable_dt(h, c, prim, 2, True, 0.0, 0.4, 0.125, 1.0, 0.0, closing)
    assert bounded == min(acoustic, 0.4 * closing.min())
    assert bounded < acoustic


def test_pad_tait():
    eos = TAIT_WATER
    V = np.array([1.0, 0.25, 1.0, 1.0, 1.0])
    rho = np.array([900.0, 950.0, np.nan, 0.0, -5.0])
    assert tait_pressure(900.0, eos) < 0.0, "set-up: Tait p(rho < rho0) with p0 = 0 must be negative"
    VU = np.column_stack([rho, np.zeros(5)]) * V[:, None]
    x = np.zeros((5, 1))
    codes = [admissibility(i, VU, V, x, TAIT, eos) for i in range(5)]
    assert codes == [PAD_OK, PAD_OK, PAD_NOT_FINITE, PAD_DENSITY, PAD_DENSITY], (
        f"PAD codes {codes}, expected OK, OK (negative Tait pressure is admissible), NaN, rho=0, rho<0")
    # momentum NaN or infinite position: not finite
    VU2 = VU.copy()
    VU2[0, 1] = np.inf
    assert admissibility(0, VU2, V, x, TAIT, eos) == PAD_NOT_FINITE, "infinite momentum must be non-finite"
    x2 = x.copy()
    x2[1, 0] = np.nan
    assert admissibility(1, VU, V, x2, TAIT, eos) == PAD_NOT_FINITE, "NaN position must be non-finite"
    got = run_detect(VU, V, VU / V[:, None], [3] * 5, [1e9, 1e9], 1e-3, use_nad=False)
    assert got == {2, 3, 4}, f"PAD flagged {got}, expected {{2, 3, 4}} (never the negative Tait pressure)"


def test_pad_stiffened():
    eos = TAMMANN_WATER
    gamma, pc = eos
    rho = 1000.0
    u = 200.0
    V = np.full(5, 0.5)
    # internal energy per volume rho e: p + pc = (gamma - 1)(rho e - pc)
    rho_e = np.array([2.0 * pc,      # p + pc > 0, p > 0
                      1.1 * pc,      # p = (g-1) 1.1 pc - g pc < 0 but p + pc > 0: admissible
                      (1 - 1e-9) * pc,  # p + pc just below 0: inadmissible (no real sound speed)
                      0.5 * pc,      # p + pc < 0
                      2.0 * pc])     # density <= 0 below
    rhos = np.array([rho, rho, rho, rho, -rho])
    U = np.column_stack([rhos, rhos * u, rho_e + 0.5 * rhos * u * u])
    VU = U * V[:, None]
    x = np.zeros((5, 1))
    p1 = (gamma - 1) * rho_e[1] - gamma * pc
    assert p1 < 0 < p1 + pc, "set-up: state 1 has p < 0 < p + pc"
    codes = [admissibility(i, VU, V, x, STIFFENED, eos) for i in range(5)]
    assert codes == [PAD_OK, PAD_OK, PAD_PRESSURE, PAD_PRESSURE, PAD_DENSITY], (
        f"PAD codes {codes}, expected OK, OK (p < 0 < p + pc), p+pc<0, p+pc<0, rho<0")
    got = run_detect(VU, V, U, [3] * 5, [1e30, 1e30, 1e30], 1e-3, use_nad=False, eos_kind=STIFFENED, eos=eos)
    assert got == {2, 3, 4}, f"PAD flagged {got}, expected {{2, 3, 4}}"


# ------------------------------------------------------------------------------------
# 8. conservation
# ------------------------------------------------------------------------------------
def r1(frame, extra=()):
    return assemble(case_from_toml((CASES / "riemann_r1.toml").read_text(), [f'frame.kind="{frame}"', *extra]))


def test_r1_lattice_edge_force_is_exactly_one():
    """sum over i in the left half of V_i sum_j 2 V_j grad W_ij = 1 on a lattice with h = 2 dx.

    It is the discrete int_0^inf W: 2 dx^2 sum_m m |W'(m dx)| with q = 1/2, 1, 3/2 gives
    (2/3)(2/4)(0.9375 + 2*0.75 + 3*0.1875) = 1 exactly. It makes the edge momentum flux exact:
    d/dt sum V rho u = p_L - p_R (the pressure force on the tube)."""
    sim = r1("eulerian")
    x, V = sim.initial.x[:, 0], sim.initial.V
    h = 2.0 * V
    dxm = x[None, :] - x[:, None]                       # x_j - x_i
    hij = 0.5 * (h[:, None] + h[None, :])
    dw = np.vectorize(lambda r, hh: -kernel_derivative(r, hh, 1))(np.abs(dxm), hij)
    Z = (2 * V[None, :] * dw * np.sign(dxm)).sum(axis=1)
    A = float((V * Z)[x < 0.05].sum())
    assert abs(A - 1.0) <= 64 * EPS, f"left-half sum of V_i Z_i = {A!r}, expected 1"
    interior = (x > 0.005) & (x < 0.095)
    assert np.abs(Z[interior]).max() <= 1e-12 / (x[1] - x[0]), f"interior zero-order sums {np.abs(Z[interior]).max():.2e}"


@pytest.mark.parametrize("order", [1, 3])
def test_r1_eulerian_mass_conserved_momentum_balances_edge_pressure(order):
    """R1 Eulerian, 5 steps (t ~ 2e-6 s): the edge states have not moved (checked), so the total mass
    changes only by round-off, and the total momentum by exactly (p_L - p_R) t (see the test above)."""
    sim = r1("eulerian", [f"scheme.order={order}"])
    state = sim.initial
    mass0, mom0 = state.VU[:, 0].sum(), state.VU[:, 1].sum()
    t, fallbacks = 0.0, 0
    for _ in range(5):
        dt = sim.integrator.stable_dt(state, 0.4, 0.125)
        state, report = sim.integrator.step(state, dt)
        t += dt
        fallbacks += report.fallbacks
    U = state.U
    edges = np.r_[0:8, 92:100]
    edge_change = np.abs(U[edges, 0] / sim.initial.U[edges, 0] - 1).max()
    assert edge_change <= 1e-12, f"set-up: edge density changed by {edge_change:.2e} (waves reached the edges)"
    if order == 3:
        assert fallbacks > 0, "set-up: MOOD never fell back at the jump (recomputation path not exercised)"
    mass_error = abs(state.VU[:, 0].sum() - mass0) / mass0
    # ~N eps per sum and per stage: 100 particles x 15 stages x eps << 1e-13
    assert mass_error <= 1e-13, f"relative mass change {mass_error:.2e}, expected 0 (<= 1e-13)"
    p_left = tait_pressure(1100.0, sim.physics.eos)
    p_right = tait_pressure(1000.0, sim.physics.eos)
    expected = (p_left - p_right) * t
    got = state.VU[:, 1].sum() - mom0
    # round-off on momenta of size ~ rho u dx summed over 100 particles, relative to the change
    assert abs(got - expected) <= 1e-12 * abs(expected) + 1e-13 * np.abs(state.VU[:, 1]).sum(), (
        f"momentum change {got!r}, expected (p_L - p_R) t = {expected!r}")


def test_r1_lagrangian_mass_conserved():
    """Lagrangian: H_i has no mass component (w_i = u_i), so mass is conserved at any time, edges or not."""
    sim = r1("lagrangian")
    state = sim.initial
    mass0 = state.VU[:, 0].sum()
    for _ in range(10):
        state, _ = sim.integrator.step(state, sim.integrator.stable_dt(state, 0.4, 0.125))
    err = abs(state.VU[:, 0].sum() - mass0) / mass0
    assert err <= 1e-13, f"relative mass change {err:.2e}, expected 0 (<= 1e-13)"


def periodic_integrator(dim, lagrangian):
    """A periodic lattice built through the numerics API (the case schema has no periodic 1D domain yet)."""
    eos = TAIT_WATER
    if dim == 1:
        x, V = cartesian([[0.0, 0.1]], [100])
        rho = np.where(np.abs(x[:, 0] - 0.05) < 0.025, 1100.0, 1000.0)  # two Riemann problems
        velocity = np.zeros((100, 1))
    else:
        x, V = cartesian([[0.0, 0.1], [0.0, 0.1]], [30, 30])
        rho = np.where(np.hypot(x[:, 0] - 0.05, x[:, 1] - 0.05) < 0.025, 1100.0, 1000.0)
        velocity = np.column_stack([np.full(900, 50.0), np.full(900, -20.0)])
    U = conservative_from_primitive(rho, velocity, None, TAIT, eos)
    _, _, c = primitives(U, TAIT, eos)
    speed = np.abs(velocity).max()
    scales = np.array([rho.max()] + [float((rho * (speed + c)).max())] * dim)
    physics = Physics(dim=dim, eos_kind=TAIT, eos=eos, lagrangian=lagrangian, beta=2.0)
    mood = Mood(cascade=(3, 1), delta_abs=1e-6 * scales, delta_rel=1e-3)
    domain = Domain(lower=np.zeros(2), period=np.array([0.1, 0.1 if dim == 2 else 0.0]))
    state = ParticleState(x, V, U * V[:, None])
    return Integrator(physics, mood, domain, state), state, c


@pytest.mark.parametrize("dim", [1, 2])
@pytest.mark.parametrize("frame", ["eulerian", "lagrangian"])
def test_periodic_conservation(dim, frame):
    """Periodic lattice, MOOD active: mass is conserved to round-off in both frames; momentum too in the
    Eulerian frame, where the zero-order sums vanish on the uniform periodic lattice (METHOD.md)."""
    integrator, state, c = periodic_integrator(dim, frame == "lagrangian")
    total0 = state.VU.sum(axis=0)
    # momentum scale: sum V rho (|u| + c)
    mom_scale = float((state.VU[:, 0] * (np.abs(state.U[:, 1:]).max() + c)).sum())
    fallbacks = 0
    steps = 10
    for _ in range(steps):
        state, report = integrator.step(state, integrator.stable_dt(state, 0.4, 0.125))
        fallbacks += report.fallbacks
    assert fallbacks > 0, "set-up: MOOD never fell back (recomputation path not exercised)"
    total = state.VU.sum(axis=0)
    mass_error = abs(total[0] - total0[0]) / total0[0]
    assert mass_error <= 1e-13, f"{dim}D {frame}: relative mass change {mass_error:.2e}, expected 0"
    if frame == "eulerian":
        mom_error = np.abs(total[1:] - total0[1:]).max() / mom_scale
        assert mom_error <= 1e-13, f"{dim}D eulerian: momentum change {mom_error:.2e} of sum V rho(|u|+c), expected 0"


# ------------------------------------------------------------------------------------
# Time integration: both SSP Runge-Kutta schemes are third order
# ------------------------------------------------------------------------------------
@pytest.mark.parametrize("lagrangian", [False, True], ids=["eulerian", "lagrangian"])
def test_ssp_runge_kutta_schemes_converge_at_third_order_in_time(lagrangian):
    """A smooth periodic acoustic wave (1D Tait, order 3, MOOD off) to a fixed time with 12, 24 and 48 steps,
    against the same discretisation with 384 steps: the semi-discrete system is the same, so the differences are
    the time integrator's alone and fall as dt^3 for SSPRK(3,3) and SSPRK(4,3) (measured: 3.00 for both, in both
    frames). SSPRK(4,3)'s stability function adds z^4/48 to SSPRK(3,3)'s Taylor polynomial: its error constant is
    smaller (half, measured), not its order."""
    eos = np.array([1000.0, 10.0, 7.0, 0.0])
    n, length = 64, 1.0
    x, V = cartesian([[0.0, length]], [n])
    phase = 2.0 * np.pi * x[:, 0] / length
    rho = 1000.0 * (1.0 + 1e-2 * np.sin(phase))
    velocity = (0.1 * np.sin(phase))[:, None]
    U = conservative_from_primitive(rho, velocity, None, TAIT, eos)
    physics = Physics(dim=1, eos_kind=TAIT, eos=eos, lagrangian=lagrangian, beta=2.0)
    domain = Domain(lower=np.zeros(2), period=np.array([length, 0.0]))
    end = 0.1 * length / 10.0  # a tenth of an acoustic crossing; 12 steps are each 0.27 h / c

    def run(stages, steps):
        state = ParticleState(x.copy(), V.copy(), U * V[:, None])
        integrator = Integrator(physics, Mood(cascade=(3,), enabled=False), domain, state, stages=stages)
        for _ in range(steps):
            state, _ = integrator.step(state, end / steps)
        return state.VU

    for name, stages in (("SSPRK(3,3)", SSPRK3), ("SSPRK(4,3)", SSPRK43)):
        reference = run(stages, 384)
        errors = [np.abs(run(stages, steps) - reference).max() for steps in (12, 24, 48)]
        orders = [math.log2(errors[k] / errors[k + 1]) for k in range(2)]
        assert errors[-1] > 1e3 * EPS * np.abs(reference).max(), f"{name}: set-up, the error is round-off"
        # the reference's own error is (48 / 384)^3 = 2e-3 of the finest error: observed order within 3 +- 0.2
        assert all(2.8 <= order <= 3.2 for order in orders), f"{name}: observed orders {orders}, expected 3"


def test_the_schema_s_ssp_coefficients_are_those_of_the_integrators_stages():
    """The case layer keeps its own table of SSP coefficients (it does not import the numerics). In Shu-Osher
    form with non-negative weights each stage is a convex blend around a forward-Euler step of f dt, so the
    scheme is SSP up to dt = C dt_FE with C = 1 / max f."""
    from sphale_cli.case.schema import SSP_COEFFICIENTS
    from sphale_cli.numerics.integrate import INTEGRATORS

    assert set(SSP_COEFFICIENTS) == set(INTEGRATORS)
    for name, stages in INTEGRATORS.items():
        assert all(a0 >= 0.0 and a1 > 0.0 and a0 + a1 == pytest.approx(1.0) for a0, a1, _ in stages), name
        assert SSP_COEFFICIENTS[name] == pytest.approx(1.0 / max(f for _, _, f in stages)), name


# ------------------------------------------------------------------------------------
# Lagrangian kinematics: a free uniform expansion is reproduced exactly
# ------------------------------------------------------------------------------------
@pytest.mark.parametrize("cascade", [(1,), (2, 1), (3, 1)], ids=["order1", "order2", "order3"])
@pytest.mark.parametrize("kind", [TAIT, STIFFENED], ids=["tait", "stiffened"])
def test_lagrangian_uniform_expansion_is_exact(kind, cascade):
    """u = a (x - x_c), uniform rho: the pressure is uniform, so every particle keeps its velocity,
    x = x_c + (x0 - x_c)(1 + a t), V = V0 (1 + a t), rho = rho0 / (1 + a t) (mass per particle).

    On the lattice with h = 2 dx the volume equation gives dV/dt = a V exactly: sum_j V_j 2 (w_ij - w_i)
    . grad W_ij = a 2 dx^2 sum_m m |W'(m dx)| = a (the same lattice identity as the edge-force test),
    and the reconstruction of a linear field is exact at every order, so there is no Rusanov jump.
    Only particles within the edges' domain of dependence (8 dx per stage: 4 dx of fluxes and 4 dx of
    MLS slopes; 6 stages) are excluded. Stiffened gas at orders 2 and 3: the energy follows the isentrope
    (p + pc)/rho^gamma = const up to the RK3 truncation, (gamma a dt)^4/24 ~ 1e-11 per step; at order 1
    the entropy rises by the Rusanov heating, computed below."""
    n, length, a = 240, 0.24, 1000.0
    xc = 0.5 * length
    x, V = cartesian([[0.0, length]], [n])
    dx = length / n
    u = a * (x - xc)
    rho = np.full(n, 1000.0)
    eos = TAIT_WATER if kind == TAIT else TAMMANN_WATER
    U = conservative_from_primitive(rho, u, np.full(n, 1e5) if kind == STIFFENED else None, kind, eos)
    physics = Physics(dim=1, eos_kind=kind, eos=eos, lagrangian=True, beta=2.0)
    state = ParticleState(x.copy(), V.copy(), U * V[:, None])
    integrator = Integrator(physics, Mood(cascade=cascade, enabled=False), Domain(np.zeros(2), np.zeros(2)), state)
    t = 0.0
    for _ in range(2):
        dt = integrator.stable_dt(state, 0.4, 0.125)
        state, _ = integrator.step(state, dt)
        t += dt
    s = 1.0 + a * t
    inner = np.abs(x[:, 0] - xc) < xc - 6 * 8 * dx
    assert inner.sum() >= 100, "set-up: too few interior particles"
    Ut = state.U
    errors = {
        "volume": np.abs(state.V / (V * s) - 1),
        "position": np.abs(state.x[:, 0] - (xc + (x[:, 0] - xc) * s)) / xc,
        "density": np.abs(Ut[:, 0] * s / rho - 1),
        "velocity": np.abs(Ut[:, 1] / Ut[:, 0] - u[:, 0]) / np.abs(u).max(),
    }
    for name, err in errors.items():
        worst = err[inner].max()
        # a handful of roundings per stage, 6 stages
        assert worst <= 1e-13, f"{name}: max relative error {worst:.2e} vs the exact expansion, expected round-off"
    if kind == STIFFENED:
        _, p, _ = primitives(Ut, kind, eos)
        gamma, pc = eos
        entropy0 = (1e5 + pc) / 1000.0 ** gamma
        change = ((p + pc) / Ut[:, 0] ** gamma / entropy0 - 1)[inner]
        if cascade[0] >= 2:
            # exact linear reconstruction: no jump at the midpoints, no dissipation: isentropic
            assert np.abs(change).max() <= 1e-10, (
                f"(p + pc)/rho^gamma changed by {np.abs(change).max():.2e}, expected isentropic (<= 1e-10)")
        else:
            # order 1: the jump u_j - u_i = a r_ij makes the Rusanov term -S/2 (rho E_j - rho E_i) heat the
            # fluid (momentum dissipation cancels between left and right neighbours, so the kinetic energy
            # is untouched). Heating per volume: S/4 rho a^2 sum_j 2 V_j |W'| r_ij^2
            # = S rho a^2 dx (1 0.9375 + 4 0.75 + 9 0.1875)/6 = 0.9375 S rho a^2 dx (METHOD.md's "0.93 S dx").
            # Corrections: the central energy flux (relative a dx / S ~ 7e-4) and a t ~ 1e-3: 1% is ample.
            c0 = math.sqrt(gamma * (1e5 + pc) / 1000.0)
            expected = (gamma - 1) * 0.9375 * c0 * 1000.0 * a * a * dx * t / (1e5 + pc)
            assert np.all(np.abs(change / expected - 1) <= 1e-2), (
                f"order 1 entropy rise {change.min():.4e}..{change.max():.4e}, expected the Rusanov heating "
                f"(gamma - 1) 0.9375 S rho a^2 dx t / (p + pc) = {expected:.4e}")


def test_smooth_extremum_relaxation_accepts_a_rising_smooth_maximum_and_keeps_a_spike():
    from sphale_cli.numerics.integrate import Domain, Physics, build_geometry
    from sphale_cli.numerics.mls import apply_operators
    from sphale_cli.numerics.mood import keep_unsmooth
    n = 60
    x = ((np.arange(n) + 0.5) / n)[:, None]
    V = np.full(n, 1.0 / n)
    physics = Physics(dim=1, eos_kind=TAIT, eos=TAIT_WATER, lagrangian=False, beta=2.0)
    geo = build_geometry(x, V, physics, Domain(np.zeros(2), np.zeros(2)))
    base = 1000.0 + 10.0 * np.cos(2 * np.pi * (x[:, 0] - 0.5))
    U_rk = np.column_stack([base, np.zeros(n)])
    lower, upper = local_bounds(geo.start, geo.index, U_rk)
    centre = n // 2
    zero = np.zeros(2)
    for candidate, expect_kept in ((U_rk + np.array([0.5, 0.0]), False),  # the whole bump rises: smooth
                                   (U_rk.copy(), True)):                  # a one-particle spike
        if expect_kept:
            candidate[centre, 0] += 0.5
        VU = candidate * V[:, None]
        flagged = np.array([centre])
        _, curvature = apply_operators(geo.start, geo.index, geo.grad_w, geo.hess_w, candidate, True)
        kept = keep_unsmooth(flagged, VU, V, x, lower, upper, np.array([1e-6, 1e-6]), 1e-3, zero, curvature,
                             geo.start, geo.index, TAIT, TAIT_WATER)
        assert (kept.size == 1) == expect_kept, (expect_kept, kept)


@pytest.mark.parametrize("operator, tolerance", [("corrected", 1e-9), ("paper", None)])
def test_corrected_viscous_operator_is_exact_for_a_quadratic_flow_on_a_perturbed_layout(operator, tolerance):
    """u = (y^2, x^2): tau is linear, div tau = mu (2, 2). The MLS gradient of a quadratic is
    exact, so the corrected difference operator must return 2 mu to round-off in the interior;
    the paper's operator is only consistent on a perturbed layout (its error is reported)."""
    from sphale_cli.numerics.integrate import Domain, Physics, build_geometry
    from sphale_cli.numerics.mls import apply_operators
    from sphale_cli.numerics.viscous import gradient_correction, viscous_rates
    rng = np.random.default_rng(3)
    m = 24
    g = (np.arange(m) + 0.5) / m
    x = np.column_stack([a.ravel() for a in np.meshgrid(g, g, indexing="ij")])
    x += rng.uniform(-0.2, 0.2, x.shape) / m
    V = np.full(len(x), 1.0 / m ** 2)
    physics = Physics(dim=2, eos_kind=TAIT, eos=TAIT_WATER, lagrangian=False, beta=2.0)
    geo = build_geometry(x, V, physics, Domain(np.zeros(2), np.zeros(2)))
    prim = np.column_stack([np.ones(len(x)), x[:, 1] ** 2, x[:, 0] ** 2])
    grad, _ = apply_operators(geo.start, geo.index, geo.grad_w, geo.hess_w, prim, True)
    mu = 0.3
    correction = (gradient_correction(geo.start, geo.index, geo.disp, geo.dist, geo.gradw, V)
                  if operator == "corrected" else np.zeros((0, 2, 2)))
    out = np.zeros((len(x), 3))
    viscous_rates(geo.start, geo.index, geo.disp, geo.dist, geo.gradw, V, prim, grad, mu, False, correction, out)
    interior = np.all((x > 0.25) & (x < 0.75), axis=1)
    force = out[interior, 1:] / V[interior, None]
    error = np.abs(force - 2.0 * mu).max() / (2.0 * mu)
    if tolerance is not None:
        assert error < tolerance, error
    else:
        assert error > 1e-6, error  # the correction matters on this layout


def _hessian_viscous_force(x, V, prim, periodic=None, energy=False):
    """Per-particle Hessian-operator viscous rows (mu = 1) over V, with the geometry it used."""
    from sphale_cli.numerics.integrate import build_geometry
    from sphale_cli.numerics.viscous import HESSIAN, hessian_viscous_rates
    dim = x.shape[1]
    physics = Physics(dim=dim, eos_kind=TAIT, eos=TAIT_WATER, lagrangian=False, beta=2.0, viscosity=1.0,
                      viscous_operator=HESSIAN)
    period = np.zeros(dim) if periodic is None else np.full(dim, periodic)
    geo = build_geometry(x, V, physics, Domain(np.zeros(dim), period))
    grad, _ = apply_operators(geo.start, geo.index, geo.grad_w, geo.hess_w, prim, True)
    _, hess = apply_operators(geo.start, geo.index, geo.grad_w, geo.viscous_hess_w,
                              np.ascontiguousarray(prim[:, 1:1 + dim]), True)
    out = np.zeros((len(x), prim.shape[1]))
    hessian_viscous_rates(V, prim, grad, hess, 1.0, energy, out)
    return out / V[:, None]


def _perturbed_square(m, seed):
    g = (np.arange(m) + 0.5) / m
    x = np.column_stack([a.ravel() for a in np.meshgrid(g, g, indexing="ij")])
    x += np.random.default_rng(seed).uniform(-0.2, 0.2, x.shape) / m
    return x, np.full(len(x), 1.0 / m ** 2)


def test_hessian_viscous_operator_is_exact_for_a_quartic_flow_on_a_perturbed_layout():
    """u = (x^4 + x y^3, y^4 - x^2 y^2): the quartic MLS fit reproduces it, so
    mu (lap u + grad div u) must come out exact (round-off of a 15 x 15 fit) in the interior."""
    x, V = _perturbed_square(24, 5)
    X, Y = x[:, 0], x[:, 1]
    prim = np.column_stack([np.ones(len(x)), X ** 4 + X * Y ** 3, Y ** 4 - X ** 2 * Y ** 2])
    # lap u = (12x^2 + 6xy, 12y^2 - 2y^2 - 2x^2); div u = 4x^3 + y^3 + 4y^3 - 2x^2 y
    lap = np.column_stack([12 * X ** 2 + 6 * X * Y, 10 * Y ** 2 - 2 * X ** 2])
    grad_div = np.column_stack([12 * X ** 2 - 4 * X * Y, 15 * Y ** 2 - 2 * X ** 2])
    force = _hessian_viscous_force(x, V, prim)[:, 1:]
    interior = np.all((x > 0.25) & (x < 0.75), axis=1)
    exact = (lap + grad_div)[interior]
    assert np.abs(force[interior] - exact).max() / np.abs(exact).max() < 1e-8


def test_hessian_viscous_operator_energy_row_is_div_of_tau_dot_u():
    """u quadratic: gradient and Hessian exact, so the energy row div(tau . u) is exact too."""
    x, V = _perturbed_square(20, 7)
    X, Y = x[:, 0], x[:, 1]
    u, v = X * Y + 0.5 * Y ** 2, X ** 2 - X * Y
    prim = np.column_stack([np.ones(len(x)), u, v, np.ones(len(x))])
    force = _hessian_viscous_force(x, V, prim, energy=True)
    ux, uy, vx, vy = Y, X + Y, 2 * X - Y, -X
    txx, txy, tyy = 2 * ux, uy + vx, 2 * vy
    # div(tau . u) = d/dx (txx u + txy v) + d/dy (txy u + tyy v), with tau linear
    dtxx_dx, dtxy_dx, dtxy_dy, dtyy_dy = 0.0, 3.0, 0.0, 0.0
    power = (dtxx_dx * u + txx * ux + dtxy_dx * v + txy * vx) + (dtxy_dy * u + txy * uy + dtyy_dy * v + tyy * vy)
    interior = np.all((x > 0.25) & (x < 0.75), axis=1)
    assert np.abs(force[interior, 3] - power[interior]).max() / np.abs(power[interior]).max() < 1e-8


def test_hessian_viscous_operator_converges_at_fourth_order_where_eq9_is_second():
    """Dissipation rate of a Taylor-Green mode, sum_i u_i . (div tau)_i, on periodic lattices:
    the relative error of eq. 9 falls as dx^2 (3.8% at dx = 1/50, the under-dissipation the
    low-Mach flux uncovers), the quartic Hessian's as dx^4. Momentum sums to zero: the weights of
    a uniform lattice are even."""
    from sphale_cli.numerics.viscous import viscous_rates
    from sphale_cli.numerics.integrate import build_geometry
    k = 2.0 * np.pi
    errors = {"hessian": [], "paper": []}
    for m in (25, 50):
        g = (np.arange(m) + 0.5) / m
        x = np.column_stack([a.ravel() for a in np.meshgrid(g, g, indexing="ij")])
        V = np.full(len(x), 1.0 / m ** 2)
        u = np.column_stack([np.sin(k * x[:, 0]) * np.cos(k * x[:, 1]), -np.cos(k * x[:, 0]) * np.sin(k * x[:, 1])])
        prim = np.column_stack([np.ones(len(x)), u])
        exact = -2.0 * k ** 2 * (u * u).sum()
        force = _hessian_viscous_force(x, V, prim, periodic=1.0)[:, 1:]
        assert np.abs(force.sum(axis=0)).max() < 1e-9 * np.abs(force).max() * len(x)
        errors["hessian"].append(abs((force * u).sum() / exact - 1.0))
        physics = Physics(dim=2, eos_kind=TAIT, eos=TAIT_WATER, lagrangian=False, beta=2.0)
        geo = build_geometry(x, V, physics, Domain(np.zeros(2), np.ones(2)))
        grad, _ = apply_operators(geo.start, geo.index, geo.grad_w, geo.hess_w, prim, True)
        out = np.zeros((len(x), 3))
        viscous_rates(geo.start, geo.index, geo.disp, geo.dist, geo.gradw, V, prim, grad, 1.0, False,
                      np.zeros((0, 2, 2)), out)
        errors["paper"].append(abs((out[:, 1:] / V[:, None] * u).sum() / exact - 1.0))
    order = {name: math.log2(e[0] / e[1]) for name, e in errors.items()}
    assert order["hessian"] > 3.5, (order, errors)
    assert 1.7 < order["paper"] < 2.3, (order, errors)
    assert errors["hessian"][1] < 1e-3 < errors["paper"][1]


@pytest.mark.parametrize("dim", [1, 2])
@pytest.mark.parametrize("kind", [TAIT, STIFFENED], ids=["tait", "stiffened"])
def test_low_mach_flux_is_consistent_antisymmetric_and_less_dissipative(kind, dim):
    """Same contract as Rusanov: G(U, U) = H(U).n, antisymmetry under swapping sides; and its
    momentum dissipation never exceeds Rusanov's (theta <= 1), its density row equals it."""
    eos = TAIT_WATER if kind == TAIT else TAMMANN_WATER
    rng = np.random.default_rng(41 + dim + 2 * kind)

    def low_mach(qL, qR, n, wn):
        return call_rusanov(qL, qR, n, wn, kind, eos, low_mach=True, mach_floor=0.01)

    states = list(flux_states(kind, dim, rng, 8))
    for q in states:
        for n in unit_normals(dim, rng, 2):
            expected, U, F = normal_flux_by_hand(q, n, 10.0, kind, eos)
            scale = np.abs(F) + 10.0 * np.abs(U) + np.abs(expected)
            assert np.all(np.abs(low_mach(q, q, n, 10.0) - expected) <= 64 * EPS * scale + 1e-300)
    for qL, qR in zip(states[::2], states[1::2]):
        for n in unit_normals(dim, rng, 2):
            g = low_mach(qL, qR, n, 5.0)
            assert np.all(np.abs(g + low_mach(qR, qL, -n, -5.0)) <= 4 * EPS * (np.abs(g) + 1.0))
            full = call_rusanov(qL, qR, n, 5.0, kind, eos)
            central = 0.5 * (call_rusanov(qL, qL, n, 5.0, kind, eos) + call_rusanov(qR, qR, n, 5.0, kind, eos))
            assert np.isclose(g[0], full[0], rtol=1e-12, atol=1e-12 * abs(full[0]))
            for v in range(1, 1 + dim):
                assert abs(g[v] - central[v]) <= abs(full[v] - central[v]) * (1 + 1e-12) + 1e-9 * abs(central[v])


# --------------------------------------------------------------------------------------------
# One Riemann solve per pair: the pair-flux path must reproduce the per-row path bit for bit
# --------------------------------------------------------------------------------------------

CASES = pathlib.Path(__file__).resolve().parent.parent / "cases"


@pytest.mark.parametrize("case_file, overrides", [
    ("ci/cavity_re100.toml", ["particles.count=[12,12]"]),            # walls: ghost pairs and slip images
    ("ci/blast_random.toml", ['frame.kind="eulerian"']),               # disordered, MOOD on
    ("riemann_r2.toml", ["particles.count=60", 'frame.kind="eulerian"']),  # stiffened gas: the energy row
    ("ci/taylor_green_re100_dx50.toml", ["particles.spacing=0.1"]),    # periodic, low-Mach flux, Hessian viscosity
])
def test_pair_fluxes_reproduce_the_per_row_evaluation_exactly(monkeypatch, case_file, overrides):
    import sphale_cli.numerics.integrate as integrate
    from sphale_cli.case import load_case
    from sphale_cli.numerics.rates import compute_rates

    checked = []
    rng = np.random.default_rng(3)

    def both_paths(active, ppd, geometry, fields, slopes, slip, physics, rates, pairs):
        compute_rates(active, ppd, geometry, fields, slopes, slip, physics, rates, pairs)
        flux, mate = pairs
        if flux.shape[0] == 0:
            return
        start, index = geometry[0], geometry[1]
        n_fluid = start.size - 1
        rows = np.repeat(np.arange(n_fluid), np.diff(start))
        fluid = index < n_fluid
        # every fluid entry has its reverse entry, which points back; ghost entries have none
        assert np.array_equal(index[mate[fluid]], rows[fluid])
        assert np.array_equal(mate[mate[fluid]], np.flatnonzero(fluid))
        assert np.all(mate[~fluid] == -1)
        no_pairs = (np.zeros((0, flux.shape[1])), np.zeros(0, dtype=np.int64))
        # mixed orders first, then the stage's own, whose rates the integrator goes on with
        for orders in (np.where(rng.random(ppd.size) < 0.3, 1, ppd).astype(np.int8), ppd):
            integrate.pair_fluxes(orders, geometry, fields, slopes, slip, physics, flux)
            compute_rates(active, orders, geometry, fields, slopes, slip, physics, rates, pairs)
            solved = [r.copy() for r in rates]
            compute_rates(active, orders, geometry, fields, slopes, slip, physics, rates, no_pairs)
            for got, expected in zip(solved, rates):
                # NaN marks a pair whose order-3 states are inadmissible (MOOD's cue): it must be NaN on both paths
                assert np.array_equal(got, expected, equal_nan=True)
        checked.append(active.size)

    monkeypatch.setattr(integrate, "compute_rates", both_paths)
    sim = assemble(load_case(CASES / case_file, overrides))
    integrator, state = sim.integrator, sim.initial
    integrator.plane_tait = False  # the generic kernels (the fast path is held to them in test_plane_tait.py)
    for _ in range(2):
        state, _ = integrator.step(state, 0.5 * integrator.stable_dt(state, 0.4, 0.125))
    assert len(checked) == 2 * len(integrator.stages)  # every stage of both steps


def test_a_lagrangian_geometry_solves_its_pairs_in_place():
    """Reverse entries are built with a fixed geometry only: rebuilt every stage they cost more than they save."""
    from sphale_cli.case import load_case
    sim = assemble(load_case(CASES / "ci" / "blast_random.toml"))
    assert sim.integrator.geometry(sim.initial).mate is None and sim.integrator._pair_flux.size == 0
