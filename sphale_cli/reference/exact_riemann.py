"""Exact Riemann solvers for the barotropic Tait EOS and the stiffened gas.

Both equations of state become the same simple form once the pressure is
shifted by the pressure at which the density vanishes, p_bar = p - p_vac:

* stiffened gas: p_bar = p + pc,
* Tait:          p_bar = p - p0 + B with B = rho0 c0^2 / gamma, so that
                 p_bar = B (rho / rho0)^gamma.

In p_bar both have c^2 = gamma p_bar / rho, and both rarefactions follow the
isentrope p_bar ~ rho^gamma (the Tait EOS is isentropic by construction).
Rarefaction curves, fans, the vacuum condition and the Newton iteration on the
star pressure (Toro, "Riemann Solvers and Numerical Methods for Fluid
Dynamics", ch. 4) are therefore shared. The two differ only in their shocks:
the stiffened gas follows the energy Hugoniot, the Tait shock keeps the
barotropic relation rho(p) (mass and momentum only), and the Tait problem has
no contact wave because the star density is the same on both sides.

Right-facing waves are handled by mirroring (x -> -x, u -> -u) so that every
wave formula is written once, for a left-facing wave.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np

WaveKind = Literal["shock", "rarefaction"]

#: Newton stops when the relative change of the star p_bar falls below this.
_RELATIVE_TOLERANCE = 1e-12
_MAX_ITERATIONS = 200

#: Shock law: (r - 1, gamma) -> (G, eps), where r = p_bar* / p_bar_K,
#: 1 - rho_K / rho* = (r - 1) G(r) and eps = (r - 1) G'(r) / G(r).
#: Writing the density jump as (r - 1) G keeps weak shocks free of 0/0.
ShockLaw = Callable[[float, float], tuple[float, float]]


@dataclass(frozen=True)
class RiemannState:
    """A constant state of the stiffened-gas Riemann problem."""

    density: float
    velocity: float
    pressure: float


@dataclass(frozen=True)
class StarState:
    """The state between the two acoustic waves (physical pressure)."""

    pressure: float
    velocity: float
    density_left: float
    density_right: float
    left_wave: WaveKind
    right_wave: WaveKind


@dataclass(frozen=True)
class _Side:
    """A constant state in shifted-pressure form."""

    density: float
    velocity: float
    pbar: float
    sound_speed: float

    def mirrored(self) -> _Side:
        return _Side(self.density, -self.velocity, self.pbar, self.sound_speed)


def _check_gamma(gamma: float) -> None:
    if not gamma > 1.0:
        raise ValueError(f"gamma must exceed 1, got {gamma}")


def _make_side(density: float, velocity: float, pbar: float, gamma: float) -> _Side:
    if not density > 0.0:
        raise ValueError(f"density must be positive, got {density}")
    if not pbar > 0.0:
        raise ValueError(f"shifted pressure p_bar = p - p_vac must be positive, got {pbar}")
    return _Side(float(density), float(velocity), float(pbar), math.sqrt(gamma * pbar / density))


def _stiffened_gas_shock_law(rm1: float, gamma: float) -> tuple[float, float]:
    """Energy Hugoniot: rho*/rho_K = (r + beta) / (beta r + 1), beta = (g-1)/(g+1)."""
    r_plus_beta = 1.0 + rm1 + (gamma - 1.0) / (gamma + 1.0)
    return 2.0 / ((gamma + 1.0) * r_plus_beta), -rm1 / r_plus_beta


def _tait_shock_law(rm1: float, gamma: float) -> tuple[float, float]:
    """Barotropic shock: the density stays rho(p), i.e. rho*/rho_K = r^(1/gamma)."""
    log_r = math.log1p(rm1)
    jump = -math.expm1(-log_r / gamma)  # 1 - rho_K / rho*
    eps = rm1 * math.exp(-(1.0 / gamma + 1.0) * log_r) / (gamma * jump) - 1.0
    return jump / rm1, eps


def _shock_jump(pbar: float, side: _Side, gamma: float, law: ShockLaw) -> tuple[float, float, float]:
    """Mass flux m, the shock law's eps and the star density behind a shock to p_bar > p_bar_K.

    From mass and momentum conservation m^2 = (p* - p_K) / (1/rho_K - 1/rho*).
    """
    rm1 = (pbar - side.pbar) / side.pbar
    g_value, eps = law(rm1, gamma)
    return math.sqrt(side.pbar * side.density / g_value), eps, side.density / (1.0 - rm1 * g_value)


def _wave_function(pbar: float, side: _Side, gamma: float, law: ShockLaw) -> tuple[float, float]:
    """Toro's f_K(p_bar) and its derivative: u* = u_L - f_L = u_R + f_R.

    Both branches are increasing and concave in p_bar and meet with equal
    slope 1/(rho_K c_K) at p_bar_K, which is what makes Newton robust.
    """
    if pbar > side.pbar:
        mass_flux, eps, _ = _shock_jump(pbar, side, gamma, law)
        return (pbar - side.pbar) / mass_flux, (1.0 + 0.5 * eps) / mass_flux
    log_ratio = math.log(pbar / side.pbar)
    exponent = (gamma - 1.0) / (2.0 * gamma)
    value = 2.0 * side.sound_speed / (gamma - 1.0) * math.expm1(exponent * log_ratio)
    slope = math.exp(-(gamma + 1.0) / (2.0 * gamma) * log_ratio) / (side.density * side.sound_speed)
    return value, slope


def _check_no_vacuum(left: _Side, right: _Side, gamma: float) -> None:
    """Toro's pressure-positivity condition: the rarefactions must not separate."""
    critical = 2.0 * (left.sound_speed + right.sound_speed) / (gamma - 1.0)
    if right.velocity - left.velocity >= critical:
        raise ValueError(
            "vacuum: u_R - u_L = "
            f"{right.velocity - left.velocity:.6g} >= 2 (c_L + c_R)/(gamma - 1) = {critical:.6g}; "
            "the rarefactions open so wide that the density would reach zero"
        )


def _two_rarefaction_guess(left: _Side, right: _Side, gamma: float) -> float:
    """Star p_bar if both waves were rarefactions: exact then, positive without vacuum."""
    z = (gamma - 1.0) / (2.0 * gamma)
    numerator = left.sound_speed + right.sound_speed - 0.5 * (gamma - 1.0) * (right.velocity - left.velocity)
    denominator = left.sound_speed * left.pbar**-z + right.sound_speed * right.pbar**-z
    return (numerator / denominator) ** (1.0 / z)


def _residual(pbar: float, left: _Side, right: _Side, gamma: float, law: ShockLaw) -> tuple[float, float]:
    """f(p_bar) = f_L + f_R + u_R - u_L, whose root is the star p_bar, and f'."""
    f_left, df_left = _wave_function(pbar, left, gamma, law)
    f_right, df_right = _wave_function(pbar, right, gamma, law)
    return f_left + f_right + right.velocity - left.velocity, df_left + df_right


def _starting_point(left: _Side, right: _Side, gamma: float, law: ShockLaw) -> tuple[float, float, float]:
    """(start, lower, upper) for Newton, with the start at or below the root.

    f is increasing and concave, so Newton from below the root climbs to it
    monotonically, while from above it can jump to p_bar <= 0. The sign of f at
    the two initial pressures tells the wave pattern: two rarefactions (the
    two-rarefaction formula is then exact), or at least one shock, whose outer
    pressure is a safe start however strong the shock (one iteration per halving
    of log(p*/start) at worst, then quadratic).
    """
    p_low, p_high = sorted((left.pbar, right.pbar))
    if _residual(p_low, left, right, gamma, law)[0] >= 0.0:
        return _two_rarefaction_guess(left, right, gamma), 0.0, p_low
    if _residual(p_high, left, right, gamma, law)[0] < 0.0:
        return p_high, p_high, math.inf
    return p_low, p_low, p_high


def _solve_star_pbar(left: _Side, right: _Side, gamma: float, law: ShockLaw) -> float:
    """Safeguarded Newton on f(p_bar) = 0 for p_bar* in (0, inf).

    The bracket [lower, upper] follows the sign of the residual; a Newton step
    leaving it (possible only through round-off, given concavity and a start
    below the root) is replaced by bisection, so iterates always stay
    admissible. Convergence is tested first, since a converged step may land
    on the bracket edge.
    """
    pbar, lower, upper = _starting_point(left, right, gamma, law)
    for _ in range(_MAX_ITERATIONS):
        residual, slope = _residual(pbar, left, right, gamma, law)
        if residual == 0.0:
            return pbar
        if residual < 0.0:
            lower = pbar
        else:
            upper = pbar
        candidate = pbar - residual / slope
        if abs(candidate - pbar) <= _RELATIVE_TOLERANCE * pbar:
            return candidate
        pbar = candidate if lower < candidate < upper else 0.5 * (lower + upper)
    raise ValueError(f"Newton iteration for the star pressure did not converge in {_MAX_ITERATIONS} iterations")


@dataclass(frozen=True)
class _Wave:
    """One acoustic wave written as left-facing: head and tail speeds, star side."""

    kind: WaveKind
    head: float
    tail: float
    outer: _Side
    star: _Side
    gamma: float

    def sample(self, xi: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(rho, u, p_bar) at similarity coordinates xi = x/t on this wave's side."""
        outer, star, gamma = self.outer, self.star, self.gamma
        density = np.full(xi.shape, outer.density, dtype=float)
        velocity = np.full(xi.shape, outer.velocity, dtype=float)
        pbar = np.full(xi.shape, outer.pbar, dtype=float)
        in_fan = (xi >= self.head) & (xi < self.tail)
        # Inside a left fan x/t = u - c and u + 2c/(gamma-1) is constant.
        fan_xi = xi[in_fan]
        fan_c = (2.0 * outer.sound_speed + (gamma - 1.0) * (outer.velocity - fan_xi)) / (gamma + 1.0)
        fan_ratio = fan_c / outer.sound_speed
        density[in_fan] = outer.density * fan_ratio ** (2.0 / (gamma - 1.0))
        velocity[in_fan] = fan_c + fan_xi
        pbar[in_fan] = outer.pbar * fan_ratio ** (2.0 * gamma / (gamma - 1.0))
        in_star = xi >= self.tail
        density[in_star] = star.density
        velocity[in_star] = star.velocity
        pbar[in_star] = star.pbar
        return density, velocity, pbar

    def mirrored_speeds(self) -> tuple[float, float]:
        """(head, tail) in the physical frame when this wave was built mirrored."""
        return -self.head, -self.tail


def _left_facing_wave(outer: _Side, pbar: float, velocity: float, gamma: float, law: ShockLaw) -> _Wave:
    """Build the wave connecting ``outer`` to the star state (p_bar*, u*)."""
    if pbar > outer.pbar:
        mass_flux, _, density = _shock_jump(pbar, outer, gamma, law)
        star = _Side(density, velocity, pbar, math.sqrt(gamma * pbar / density))
        speed = outer.velocity - mass_flux / outer.density
        return _Wave("shock", speed, speed, outer, star, gamma)
    density = outer.density * (pbar / outer.pbar) ** (1.0 / gamma)
    star = _Side(density, velocity, pbar, math.sqrt(gamma * pbar / density))
    return _Wave(
        "rarefaction",
        outer.velocity - outer.sound_speed,
        velocity - star.sound_speed,
        outer,
        star,
        gamma,
    )


class _ShiftedPressureRiemann:
    """The shared exact solver in p_bar; the public classes convert the EOS."""

    def __init__(self, left: _Side, right: _Side, gamma: float, law: ShockLaw) -> None:
        _check_no_vacuum(left, right, gamma)
        pbar = _solve_star_pbar(left, right, gamma, law)
        f_left, _ = _wave_function(pbar, left, gamma, law)
        f_right, _ = _wave_function(pbar, right, gamma, law)
        self.pbar = pbar
        self.velocity = 0.5 * (left.velocity + right.velocity) + 0.5 * (f_right - f_left)
        self.left = _left_facing_wave(left, pbar, self.velocity, gamma, law)
        self.right_mirrored = _left_facing_wave(right.mirrored(), pbar, -self.velocity, gamma, law)

    def wave_speeds(self) -> dict[str, float]:
        right_head, right_tail = self.right_mirrored.mirrored_speeds()
        return {
            "left_head": self.left.head,
            "left_tail": self.left.tail,
            "right_tail": right_tail,
            "right_head": right_head,
        }

    def sample(self, x: np.ndarray, t: float, x0: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(rho, u, p_bar) at positions x and time t >= 0; x <= x0 is left at t = 0."""
        x = np.asarray(x, dtype=float)
        if t < 0.0:
            raise ValueError(f"time must be non-negative, got {t}")
        if t == 0.0:
            is_left = x <= x0
            xi = np.where(is_left, -np.inf, np.inf)
        else:
            xi = (x - x0) / t
            is_left = xi <= self.velocity
        density, velocity, pbar = np.empty_like(x), np.empty_like(x), np.empty_like(x)
        density[is_left], velocity[is_left], pbar[is_left] = self.left.sample(xi[is_left])
        is_right = ~is_left
        density[is_right], mirrored_velocity, pbar[is_right] = self.right_mirrored.sample(-xi[is_right])
        velocity[is_right] = -mirrored_velocity
        return density, velocity, pbar


class StiffenedGasRiemann:
    """Exact solution for the stiffened gas p = (gamma - 1) rho e - gamma pc.

    Toro's ideal-gas solver applied to p_bar = p + pc: left wave, contact at
    u*, right wave.
    """

    def __init__(self, left: RiemannState, right: RiemannState, gamma: float, pc: float = 0.0) -> None:
        _check_gamma(gamma)
        self.gamma = gamma
        self.pc = pc
        self._core = _ShiftedPressureRiemann(
            _make_side(left.density, left.velocity, left.pressure + pc, gamma),
            _make_side(right.density, right.velocity, right.pressure + pc, gamma),
            gamma,
            _stiffened_gas_shock_law,
        )
        self.star = StarState(
            pressure=self._core.pbar - pc,
            velocity=self._core.velocity,
            density_left=self._core.left.star.density,
            density_right=self._core.right_mirrored.star.density,
            left_wave=self._core.left.kind,
            right_wave=self._core.right_mirrored.kind,
        )

    def wave_speeds(self) -> dict[str, float]:
        """Rarefaction head/tail and shock speeds (head == tail), plus the contact."""
        return {**self._core.wave_speeds(), "contact": self._core.velocity}

    def sample(self, x: np.ndarray, t: float, x0: float) -> dict[str, np.ndarray]:
        """Density, velocity, pressure and specific internal energy at (x, t); x <= x0 is left at t = 0."""
        density, velocity, pbar = self._core.sample(x, t, x0)
        pressure = pbar - self.pc
        return {
            "density": density,
            "velocity": velocity,
            "pressure": pressure,
            "internal_energy": (pressure + self.gamma * self.pc) / ((self.gamma - 1.0) * density),
        }


class TaitRiemann:
    """Exact solution for the barotropic Tait EOS (two acoustic waves, no contact).

    p = B ((rho/rho0)^gamma - 1) + p0 with B = rho0 c0^2 / gamma, so that
    p_bar = p - p0 + B = B (rho/rho0)^gamma and c^2 = gamma p_bar / rho.
    """

    def __init__(
        self,
        left_density: float,
        left_velocity: float,
        right_density: float,
        right_velocity: float,
        rho0: float,
        c0: float,
        gamma: float,
        p0: float = 0.0,
    ) -> None:
        _check_gamma(gamma)
        self.rho0, self.c0, self.gamma, self.p0 = rho0, c0, gamma, p0
        self.stiffness = rho0 * c0**2 / gamma
        self._core = _ShiftedPressureRiemann(
            _make_side(left_density, left_velocity, self._pbar(left_density), gamma),
            _make_side(right_density, right_velocity, self._pbar(right_density), gamma),
            gamma,
            _tait_shock_law,
        )
        self.star = StarState(
            pressure=float(self.pressure_of_density(self._core.left.star.density)),
            velocity=self._core.velocity,
            density_left=self._core.left.star.density,
            density_right=self._core.right_mirrored.star.density,
            left_wave=self._core.left.kind,
            right_wave=self._core.right_mirrored.kind,
        )

    def _pbar(self, density: float) -> float:
        if not density > 0.0:
            raise ValueError(f"density must be positive, got {density}")
        return self.stiffness * (density / self.rho0) ** self.gamma

    def pressure_of_density(self, density: float | np.ndarray) -> float | np.ndarray:
        """The Tait EOS itself; expm1 keeps p - p0 << B accurate in weakly compressible flow."""
        return self.p0 + self.stiffness * np.expm1(self.gamma * np.log(np.asarray(density) / self.rho0))

    def density_of_pressure(self, pressure: float) -> float:
        """rho(p) = rho0 ((p - p0) gamma / (rho0 c0^2) + 1)^(1/gamma)."""
        return self.rho0 * ((pressure - self.p0) / self.stiffness + 1.0) ** (1.0 / self.gamma)

    def wave_speeds(self) -> dict[str, float]:
        """Rarefaction head/tail and shock speeds (head == tail)."""
        return self._core.wave_speeds()

    def sample(self, x: np.ndarray, t: float, x0: float) -> dict[str, np.ndarray]:
        """Density, velocity and pressure at (x, t); x <= x0 is left at t = 0."""
        density, velocity, _ = self._core.sample(x, t, x0)
        return {"density": density, "velocity": velocity, "pressure": self.pressure_of_density(density)}
