"""Couette and Poiseuille start-up solutions (eqs. 17-18): initial state, steady state, walls, PDE."""
import math

import numpy as np
import pytest

from sphale_cli.reference import analytic
from sphale_cli.reference.analytic import couette_velocity, poiseuille_peak, poiseuille_velocity

L, NU, UP, FX = 1.0, 0.1, 1.0, 0.8
S_INSIDE = np.linspace(0.0, 1.0, 41)[1:-1]


@pytest.fixture(autouse=True)
def _raise_on_fp_errors():
    with np.errstate(all="raise"):
        yield


def test_initial_state_is_rest_adaptive():
    assert np.all(couette_velocity(S_INSIDE, 0.0, L, UP, NU) == 0.0)
    assert np.all(poiseuille_velocity(S_INSIDE, 0.0, L, FX, NU) == 0.0)
    # the plate itself moves from t = 0 on
    assert couette_velocity(L, 0.0, L, UP, NU) == UP
    # and just after the start the fluid away from the plate has not felt it
    assert np.max(np.abs(couette_velocity(S_INSIDE[:-4], 1e-8, L, UP, NU))) < 1e-14
    assert np.max(np.abs(poiseuille_velocity(S_INSIDE, 1e-8, L, FX, NU) - FX * 1e-8)) < 1e-14


@pytest.mark.parametrize("terms", [50, 200, 1000])
def test_initial_state_of_truncated_series_within_documented_bound(terms):
    couette = couette_velocity(S_INSIDE, 0.0, L, UP, NU, terms=terms)
    couette_bound = 2.0 * UP / (math.pi * (terms + 1) * np.cos(0.5 * np.pi * S_INSIDE / L))
    assert np.all(np.abs(couette) <= couette_bound)
    poiseuille = poiseuille_velocity(S_INSIDE, 0.0, L, FX, NU, terms=terms)
    assert np.max(np.abs(poiseuille)) <= FX * L ** 2 / (4.0 * NU * math.pi ** 3 * terms ** 2)


def test_steady_states():
    t = 1e4  # nu t / L^2 = 1000: transients exp(-pi^2 1000)
    y = np.linspace(0.0, L, 101)
    assert np.max(np.abs(couette_velocity(y, t, L, UP, NU) - UP * y / L)) < 1e-14
    steady = FX / (2.0 * NU) * y * (L - y)
    assert np.max(np.abs(poiseuille_velocity(y, t, L, FX, NU) - steady)) < 1e-14
    assert poiseuille_peak(FX, L, NU) == pytest.approx(1.0, rel=1e-15)
    assert float(poiseuille_velocity(0.5 * L, t, L, FX, NU)) == pytest.approx(1.0, rel=1e-14)
    assert np.all(poiseuille_velocity(y[1:-1], 3.0, L, FX, NU) > 0.0)  # the physical sign


@pytest.mark.parametrize("t", [1e-4, 0.01, 0.15, 0.2, 0.5, 3.0, 50.0])
def test_wall_values(t):
    assert abs(couette_velocity(0.0, t, L, UP, NU)) < 1e-14
    assert abs(couette_velocity(L, t, L, UP, NU) - UP) < 1e-14
    assert abs(poiseuille_velocity(0.0, t, L, FX, NU)) < 1e-14
    assert abs(poiseuille_velocity(L, t, L, FX, NU)) < 1e-14


@pytest.mark.parametrize("tau", [0.002, 0.01, analytic.SWITCH_TAU, 0.05])
def test_fourier_and_image_series_agree(tau):
    s = np.linspace(0.0, 1.0, 51)
    assert np.max(np.abs(analytic._couette_fourier(s, tau, 3000) - analytic._couette_images(s, tau))) < 1e-13
    assert np.max(np.abs(analytic._poiseuille_fourier(s, tau, 3000) - analytic._poiseuille_images(s, tau))) < 1e-14


def test_adaptive_matches_long_series():
    s = np.linspace(0.0, 1.0, 21)
    for t in (0.05, 0.2, 0.21, 1.0, 7.0):
        assert np.max(np.abs(couette_velocity(s, t, L, UP, NU) - couette_velocity(s, t, L, UP, NU, terms=3000))) \
            < 1e-13
        assert np.max(np.abs(poiseuille_velocity(s, t, L, FX, NU)
                             - poiseuille_velocity(s, t, L, FX, NU, terms=3000))) < 1e-13


def _pde_check(f, y, t, forcing, hy=1e-3, ht=1e-4):
    """Residual of u_t = nu u_yy + forcing by central differences, and its bound from the truncation
    error (ht^2/6 |u_ttt| + nu hy^2/12 |u_yyyy|, derivatives estimated on a coarser stencil) and roundoff."""
    u_t = (f(y, t + ht) - f(y, t - ht)) / (2.0 * ht)
    u_yy = (f(y + hy, t) - 2.0 * f(y, t) + f(y - hy, t)) / hy ** 2
    residual = abs(u_t - NU * u_yy - forcing)
    H, K = 5.0 * hy, 5.0 * ht
    u_yyyy = (f(y + 2 * H, t) - 4 * f(y + H, t) + 6 * f(y, t) - 4 * f(y - H, t) + f(y - 2 * H, t)) / H ** 4
    u_ttt = (f(y, t + 2 * K) - 2 * f(y, t + K) + 2 * f(y, t - K) - f(y, t - 2 * K)) / (2 * K ** 3)
    scale = max(abs(f(y, t)), 1.0)
    bound = 2.0 * (ht ** 2 / 6.0 * abs(u_ttt) + NU * hy ** 2 / 12.0 * abs(u_yyyy)) \
        + 1e-15 * scale * (1.0 / ht + 4.0 * NU / hy ** 2)
    return residual, bound, abs(u_t)


# (y, t): t = 0.05, 0.15 use the image series (tau < 0.02), t = 0.5, 2 the Fourier series
@pytest.mark.parametrize("y, t", [(0.85, 0.05), (0.6, 0.15), (0.4, 0.5), (0.7, 2.0)])
def test_couette_satisfies_heat_equation(y, t):
    residual, bound, rate = _pde_check(lambda yy, tt: float(couette_velocity(yy, tt, L, UP, NU)), y, t, 0.0)
    assert residual <= bound
    assert bound < 1e-3 * rate  # the check has teeth: the tolerance is far below u_t


@pytest.mark.parametrize("y, t", [(0.1, 0.05), (0.25, 0.15), (0.4, 0.5), (0.7, 2.0)])
def test_poiseuille_satisfies_forced_heat_equation(y, t):
    residual, bound, rate = _pde_check(lambda yy, tt: float(poiseuille_velocity(yy, tt, L, FX, NU)), y, t, FX)
    assert residual <= bound
    assert bound < 1e-3 * max(rate, FX)


def test_bad_arguments():
    with pytest.raises(ValueError):
        couette_velocity(0.5, -1.0, L, UP, NU)
    with pytest.raises(ValueError):
        poiseuille_velocity(0.5, 1.0, L, FX, 0.0)
    with pytest.raises(ValueError):
        couette_velocity(0.5, 1.0, 0.0, UP, NU)
