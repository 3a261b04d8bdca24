"""Transient plane Couette and Poiseuille flows started from rest (paper eqs. 17 and 18).

Both solve u_t = nu u_yy + fx on 0 < y < L with u(y, 0) = 0 and u(0, t) = 0:

* Couette (eq. 17): fx = 0, the top plate moves impulsively at t = 0, u(L, t) = u_p,

      u = u_p y/L + sum_{n>=1} 2 u_p/(n pi) (-1)^n sin(n pi y/L) exp(-nu n^2 pi^2 t/L^2);

* Poiseuille (eq. 18, *physical sign*): both plates fixed, u(L, t) = 0, driven by fx,

      u = fx/(2 nu) y (L - y)
          - sum_{n>=0} 4 fx L^2/(nu pi^3 (2n+1)^3) sin((2n+1) pi y/L) exp(-(2n+1)^2 pi^2 nu t/L^2).

  The paper prints ``fx/(2 nu) y (y - L) + sum ...``, which is the negative of this (u < 0
  for fx > 0). The sign here follows from the steady balance nu u'' = -fx with u = 0 on
  both walls, u_s = fx/(2 nu) y (L - y) >= 0, peak u_s(L/2) = fx L^2/(8 nu) (the paper's
  u_peak), and from the sine series y (L - y) = sum_{odd m} 8 L^2/(m pi)^3 sin(m pi y/L),
  which makes the transient cancel u_s at t = 0.

Truncation (``terms=None``, the default): the sums are evaluated so that the truncation
error is below 1e-14 of the velocity scale (u_p, resp. fx L^2/(8 nu)) at every t > 0.
With tau = nu t / L^2, the Fourier series above is used for tau >= 0.02 (at most ~13
terms are needed there) and, for tau < 0.02, where the Fourier series would need ever more
terms (at t -> 0 the Couette series converges only like 1/n, with a Gibbs overshoot near
y = L), the equivalent method-of-images series, which converges the faster the smaller t:

      Couette:    u = u_p sum_{k>=0} [erfc(((2k+1)L - y)/(2 sqrt(nu t))) - erfc(((2k+1)L + y)/(2 sqrt(nu t)))]
      Poiseuille: u = fx t (1 - 4 sum_{k>=0} (-1)^k [i2erfc((kL + y)/(2 sqrt(nu t)))
                                                       + i2erfc(((k+1)L - y)/(2 sqrt(nu t)))])

with i2erfc(z) = ((1 + 2 z^2) erfc(z) - 2 z exp(-z^2)/sqrt(pi))/4 (4 t i2erfc(d/(2 sqrt(nu t)))
is the half-space response to a wall value rising like t). At t = 0 the initial state is
returned exactly: 0 for 0 <= y < L, and for Couette u_p at y = L (the plate).

``terms=N`` instead sums exactly N Fourier terms (Couette n = 1..N, Poiseuille n = 0..N-1)
at every t, as printed in the paper. Its truncation error is largest at t = 0, where by Abel
summation (the partial sums of (-1)^n sin(n pi s) are bounded by 1/cos(pi s/2))
|u_Couette(y, 0)| <= 2 |u_p| / (pi (N + 1) cos(pi y/(2L))), i.e. slow near the plate, where
the Gibbs undershoot reaches -0.179 u_p for every N (9% of the jump 2 u_p of the odd periodic
extension), and |u_Poiseuille(y, 0)| <= |fx| L^2/(4 nu pi^3 N^2) (from
sum_{n>=N} (2n+1)^-3 <= 1/(16 N^2)).

y may be an array (scalars give 0-d arrays); t is a scalar >= 0; only 0 <= y <= L is meaningful.
"""
from __future__ import annotations

import math

import numpy as np

TOLERANCE = 1e-14   # truncation error of the adaptive sums, relative to the velocity scale
SWITCH_TAU = 0.02   # tau = nu t/L^2 below which the image series replaces the Fourier series

_EXP_CUTOFF = 600.0  # exp(-600) ~ 3e-261: modes beyond are zero for every purpose
_erfc_raw = np.vectorize(math.erfc, otypes=[float])


def _erfc(z) -> np.ndarray:
    """erfc, set to 0 beyond z = 26 (erfc(26) ~ 6e-296) so that it never underflows."""
    z = np.asarray(z, dtype=float)
    out = np.where(z < 0.0, 2.0, 0.0)
    live = np.abs(z) < 26.0
    out[live] = _erfc_raw(z[live])
    return out


def _i2erfc(z: np.ndarray) -> np.ndarray:
    """Second repeated integral of erfc: i2erfc(0) = 1/4, decaying like exp(-z^2)/z^3 (0 beyond z = 25)."""
    z = np.asarray(z, dtype=float)
    out = np.zeros_like(z)
    live = z < 25.0  # z >= 0 here
    zl = z[live]
    out[live] = 0.25 * ((1.0 + 2.0 * zl * zl) * _erfc(zl) - 2.0 / math.sqrt(math.pi) * zl * np.exp(-zl * zl))
    return out


def _modes(first: int, step: int, terms: int, tau: float, ndim: int) -> np.ndarray:
    """Mode numbers first, first + step, ... (terms of them) whose exp(-pi^2 tau m^2) does not
    vanish in double precision (the rest are dropped, so no underflow is ever evaluated)."""
    m = first + step * np.arange(terms, dtype=float)
    return m[np.pi ** 2 * tau * m * m < _EXP_CUTOFF].reshape((-1,) + (1,) * ndim)


def _check(y, t: float, L: float, nu: float) -> tuple[np.ndarray, float]:
    if not L > 0.0:
        raise ValueError(f"L = {L}: the plate distance must be positive")
    if not nu > 0.0:
        raise ValueError(f"nu = {nu}: the kinematic viscosity must be positive")
    t = float(t)
    if not t >= 0.0:
        raise ValueError(f"t = {t}: the solutions start from rest at t = 0")
    return np.asarray(y, dtype=float) / L, nu * t / (L * L)


def _fourier_terms(tau: float, first: int, step: int, power: int, coefficient: float) -> int:
    """Smallest count of terms m = first, first + step, ... whose neglected tail, relative to the
    velocity scale at most coefficient * sum_{m >= M} exp(-a m^2)/m^power
    <= coefficient * exp(-a M^2)/M^power / (1 - exp(-a (2M + step) step)), a = pi^2 tau,
    with M the first neglected m, is below TOLERANCE."""
    a = math.pi ** 2 * tau
    count = 1
    while True:
        m_next = first + count * step
        tail = coefficient * math.exp(-a * m_next ** 2) / m_next ** power / (1.0 - math.exp(-a * (2 * m_next + step) * step))
        if tail < TOLERANCE:
            return count
        count += 1


def _couette_fourier(s: np.ndarray, tau: float, terms: int) -> np.ndarray:
    """Eq. 17 over u_p, n = 1..terms, at s = y/L."""
    n = _modes(1, 1, terms, tau, s.ndim)
    series = 2.0 / (n * np.pi) * (-1.0) ** n * np.sin(n * np.pi * s) * np.exp(-(n * np.pi) ** 2 * tau)
    return s + series.sum(axis=0)


def _couette_images(s: np.ndarray, tau: float) -> np.ndarray:
    """The image (erfc) series over u_p; needs tau > 0."""
    z = 0.5 / math.sqrt(tau)
    out = np.zeros_like(s)
    k = 0
    while True:
        out += _erfc(((2 * k + 1) - s) * z) - _erfc(((2 * k + 1) + s) * z)
        # the next pair is bounded by erfc((2k + 2 - s) z) <= erfc((2k + 1) z) for s <= 1
        if math.erfc((2 * k + 1) * z) < TOLERANCE:
            return out
        k += 1


def _poiseuille_fourier(s: np.ndarray, tau: float, terms: int) -> np.ndarray:
    """Eq. 18 (physical sign) over fx L^2/nu, n = 0..terms-1, at s = y/L."""
    m = _modes(1, 2, terms, tau, s.ndim)
    series = 4.0 / (np.pi ** 3 * m ** 3) * np.sin(m * np.pi * s) * np.exp(-(m * np.pi) ** 2 * tau)
    return 0.5 * s * (1.0 - s) - series.sum(axis=0)


def _poiseuille_images(s: np.ndarray, tau: float) -> np.ndarray:
    """The image (i2erfc) series over fx L^2/nu (so fx t -> tau); needs tau > 0."""
    z = 0.5 / math.sqrt(tau)
    acc = np.zeros_like(s)
    k = 0
    while True:
        acc += (-1.0) ** k * (_i2erfc((k + s) * z) + _i2erfc((k + 1 - s) * z))
        # alternating, decreasing terms: the tail is below the next term, <= 2 i2erfc(k z) <= erfc(k z)
        if 4.0 * tau * math.erfc((k + 1) * z) < TOLERANCE / 8.0:
            return tau * (1.0 - 4.0 * acc)
        k += 1


def couette_velocity(y, t: float, L: float, u_plate: float, nu: float, terms: int | None = None) -> np.ndarray:
    """u(y, t) of eq. 17: fluid at rest, top plate (y = L) moving at u_plate from t = 0, bottom (y = 0) fixed.

    terms=None: adaptive, truncation error < 1e-14 u_plate for t > 0 and the exact initial state
    at t = 0 (see the module docstring); terms=N: exactly N terms of the printed series.
    """
    s, tau = _check(y, t, L, nu)
    if terms is not None:
        return u_plate * _couette_fourier(s, tau, int(terms))
    if tau == 0.0:
        return np.where(s >= 1.0 - 1e-12, float(u_plate), 0.0)
    if tau < SWITCH_TAU:
        return u_plate * _couette_images(s, tau)
    return u_plate * _couette_fourier(s, tau, _fourier_terms(tau, 1, 1, 1, 2.0 / math.pi))


def poiseuille_velocity(y, t: float, L: float, fx: float, nu: float, terms: int | None = None) -> np.ndarray:
    """u(y, t) of eq. 18 with the physical sign: fluid at rest between fixed plates at y = 0 and L,
    body force fx from t = 0; steady state fx/(2 nu) y (L - y), peak fx L^2/(8 nu).

    terms=None: adaptive, truncation error < 1e-14 fx L^2/(8 nu) for t > 0 and exactly 0 at t = 0;
    terms=N: exactly N terms (n = 0..N-1) of the series.
    """
    s, tau = _check(y, t, L, nu)
    scale = fx * L * L / nu
    if terms is not None:
        return scale * _poiseuille_fourier(s, tau, int(terms))
    if tau == 0.0:
        return np.zeros_like(s)
    if tau < SWITCH_TAU:
        return scale * _poiseuille_images(s, tau)
    return scale * _poiseuille_fourier(s, tau, _fourier_terms(tau, 1, 2, 3, 32.0 / math.pi ** 3))


def poiseuille_peak(fx: float, L: float, nu: float) -> float:
    """Steady centreline speed fx L^2/(8 nu)."""
    return fx * L * L / (8.0 * nu)
